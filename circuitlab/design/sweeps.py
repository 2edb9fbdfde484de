"""What ``circuitlab sweep`` sweeps: a design folder (or netlist), its output, analysis and DC variable.

:func:`sweep_problem` reads a design (its linear circuit, ``[io]`` output, input, analysis and DC
variable) or a plain netlist (AC, the node given); :meth:`SweepProblem.split_axes` picks the DC
variable among the swept axes (default the design's swept ``.param`` over its range).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from circuitlab.data_classes import dataclass
from circuitlab.errors import CircuitlabError

__all__ = ["SweepProblem", "sweep_problem"]


@dataclass(frozen=True)
class SweepProblem:
    """A circuit to sweep, with what the design says about it.

    Attributes
    ----------
    circuit, node, analysis, source
        The circuit (a design's linear one), output node, ``"ac"`` or ``"dc"``, exciting source.
    dc_param, dc_range
        The design's DC variable (``.param``) and its range (``None`` for a netlist).
    inputs, folders
        Files never to overwrite; folders outputs must stay out of (the design's).
    design
        The loaded design, or None for a netlist.
    """

    circuit: Any
    node: str
    analysis: str
    source: str | None = None
    dc_param: str | None = None
    dc_range: tuple[float, float] | None = None
    inputs: tuple[Any, ...] = ()
    folders: tuple[Any, ...] = ()
    design: Any = None

    def split_axes(self, axes: Sequence[Any], *, points: int) -> tuple[Any, list[Any]]:
        """``(DC variable, other axes)``: the axis of :attr:`dc_param`, else ``points`` values over :attr:`dc_range`."""
        import numpy as np

        from circuitlab.analysis.sweep import SweepAxis
        from circuitlab.budgets import require

        variable = next((a for a in axes if self.dc_param and a.name.lower() == self.dc_param.lower()), None)
        if variable is None:
            if self.dc_param is None or self.dc_range is None:
                raise CircuitlabError("a DC sweep needs the swept .param: give it with --param NAME=start:stop:points")
            require("sweep_points", points, "--points")
            variable = SweepAxis(self.dc_param, np.linspace(*self.dc_range, points))
        return variable, [a for a in axes if a is not variable]

    def sweeps_force(self) -> bool:
        """Whether the DC variable is the design's FSR force (the x axis is then "force F (N)")."""
        fsr = self.design.parts.fsr if self.design is not None and self.dc_param is not None else None
        return fsr is not None and fsr.force_param.lower() == self.dc_param.lower()


def sweep_problem(path: str | Path, *, node: str | None = None, analysis: str | None = None) -> SweepProblem:
    """The :class:`SweepProblem` of a design folder / ``design.toml`` or a SPICE netlist.

    Parameters
    ----------
    path
        A design folder, its ``design.toml``, or a netlist (then ``node`` is required, analysis AC).
    node, analysis
        Override the design's ``[io]`` output and analysis.
    """
    target = Path(path)
    if target.is_dir() or target.suffix.lower() == ".toml":
        from circuitlab.design import load_design

        design = load_design(target)
        return SweepProblem(design.linear_circuit(), node or design.io.output, analysis or design.io.analysis,
                            design.io.input, design.io.dc_param, design.io.dc_range or design.spec.force_range_n,
                            tuple(design.input_files), (design.folder,), design)
    from circuitlab.netlist.circuit import Circuit

    circuit = Circuit.from_spice(target)
    if not node:
        raise CircuitlabError("--node is required when sweeping a plain netlist")
    return SweepProblem(circuit, node, analysis or "ac", inputs=tuple(circuit.input_files or (target,)))
