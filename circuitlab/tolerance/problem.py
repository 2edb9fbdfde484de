"""What a tolerance run analyses: a circuit (or design), its output node and its tolerances.

:func:`load_problem` reads a netlist or a design folder, applies ``NAME=VALUE`` settings and
merges the design's ``[tolerances]`` with extra tolerance entries (the ``--tol`` texts of
``circuitlab mc`` and ``wc``): an extra entry replaces everything the design says about the
elements or ``.param`` it matches.  :meth:`ToleranceProblem.limits_for` chooses the limits a
metric is judged against (given ones, else the design's matching ``[spec]`` target), as ``mc`` and
``wc`` do.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import field
from pathlib import Path
from typing import Any

from circuitlab.data_classes import dataclass
from circuitlab.errors import DesignError
from circuitlab.tolerance.designs import design_tolerances
from circuitlab.tolerance.sampling import ToleranceSet, parse_tolerance_entry
from circuitlab.values import parse_assignments

__all__ = ["ToleranceProblem", "load_problem", "merge_tolerances", "tolerance_entries"]


@dataclass(frozen=True)
class ToleranceProblem:
    """A circuit with its output node and tolerances, and the design it came from if any.

    Attributes
    ----------
    circuit
        The circuit, with ``settings`` applied.
    node
        The output node.
    tolerances
        The merged :class:`~circuitlab.tolerance.sampling.ToleranceSet`.
    inputs
        The input files (never overwritten by outputs).
    design
        The loaded :class:`~circuitlab.design.Design`, or ``None`` for a netlist.
    settings
        Element or ``.param`` name -> value text applied to the circuit.
    """

    circuit: Any
    node: str
    tolerances: ToleranceSet
    inputs: tuple[str | Path, ...]
    design: Any = None
    settings: Mapping[str, str] = field(default_factory=dict)

    def limits_for(self, metric: Any, *, lower: float | None = None, upper: float | None = None,
                   use_spec: bool = True, ideal_opamps: bool = False, edge_given: bool = True,
                   band_given: bool = False) -> Any:
        """The :class:`~circuitlab.tolerance.spec_limits.MetricLimits` of ``metric`` on this problem.

        :func:`~circuitlab.tolerance.spec_limits.resolve_limits` with this problem's design and settings.
        """
        from circuitlab.tolerance.spec_limits import resolve_limits

        return resolve_limits(self.design, metric, lower=lower, upper=upper, use_spec=use_spec,
                              ideal_opamps=ideal_opamps, at=self.settings, edge_given=edge_given,
                              band_given=band_given)


def tolerance_entries(texts: Sequence[str], *, distribution: str = "gauss", sigmas: float = 3.0) -> ToleranceSet:
    """The :class:`ToleranceSet` of tolerance texts (``"R*=1%"``, ``"C*=5%,common=3%"``), in order.

    Parameters
    ----------
    texts
        Entries as :func:`~circuitlab.tolerance.sampling.parse_tolerance_entry` reads them.
    distribution, sigmas
        Law and sigma span of entries that do not name their own.

    Examples
    --------
    >>> [item.pattern for item in tolerance_entries(["R*=1%", "C1=5%"]).items]
    ['R*', 'C1']
    """
    return ToleranceSet(tuple(item for text in texts
                              for item in parse_tolerance_entry(text, distribution=distribution, sigmas=sigmas)))


def merge_tolerances(design: Any, circuit: Any, extra: ToleranceSet) -> ToleranceSet:
    """The design's ``[tolerances]`` with ``extra`` on top (``extra`` wins for what it matches).

    Parameters
    ----------
    design, circuit, extra
        A loaded design (or None: ``extra`` alone), the circuit ``extra`` is resolved against, the extra set.

    Examples
    --------
    >>> [item.pattern for item in merge_tolerances(None, None, tolerance_entries(["R1=1%"])).items]
    ['R1']
    """
    if design is None:
        return extra
    covered = frozenset(p.upper() for p in extra.resolve(circuit).paths) if extra.items else frozenset()
    return design_tolerances(design, skip=covered) + extra


def load_problem(
    path: str | Path,
    *,
    node: str | None = None,
    at: Sequence[str] = (),
    tolerances: Sequence[str] = (),
    distribution: str = "gauss",
    sigmas: float = 3.0,
    temperature: tuple[float, float] | None = None,
) -> ToleranceProblem:
    """Read a netlist or design folder and merge its tolerances with ``tolerances`` entries.

    Parameters
    ----------
    path
        A SPICE netlist, or a design folder / its ``design.toml``.
    node
        Output node; default a design's ``[io] output``.
    at
        ``NAME=VALUE`` settings applied first (e.g. ``F=0.2`` for the FSR force).
    tolerances
        Extra tolerance entries (``"R*=1%"``, ``"C*=5%,common=3%"``), see
        :func:`~circuitlab.tolerance.sampling.parse_tolerance_entry`.
    distribution, sigmas
        Law and sigma span of the extra entries (a design's own entries keep theirs).
    temperature
        Board temperature range (degC) for temperature coefficients; default a
        design's ``[tolerances] temperature``.

    Raises
    ------
    circuitlab.errors.DesignError
        No tolerances at all, or no output node.
    """
    from circuitlab.netlist.circuit import Circuit

    path = Path(path)
    design = None
    if path.is_dir() or path.suffix.lower() == ".toml":
        from circuitlab.design import load_design

        design = load_design(path)
        circuit = design.circuit
        node = node or design.io.output
        inputs = tuple(design.input_files)
    else:
        circuit = Circuit.from_spice(path)
        inputs = tuple(circuit.input_files or (path,))
    settings = parse_assignments(at, option="--at")
    if settings:
        circuit = circuit.with_values(settings)
    entries = tuple(item for text in tolerances  # a ToleranceSet only with the temperature below
                    for item in parse_tolerance_entry(text, distribution=distribution, sigmas=sigmas))
    extra = ToleranceSet(entries, temperature=temperature or (design.temperature if design is not None else None),
                         off_board=design.off_board if design is not None else frozenset())
    merged = merge_tolerances(design, circuit, extra)
    if not merged.items:
        raise DesignError("no tolerances: give --tol NAME=PCT% (e.g. --tol 'R*=1%')")
    if not node:
        raise DesignError("no output node: give --node")
    return ToleranceProblem(circuit, node, merged, inputs, design, settings)
