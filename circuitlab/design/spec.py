"""Evaluating a design's ``[spec]`` targets: closed forms and measurements.

Each target may carry a ``formula`` (a closed form of element values and
``.param`` names, evaluated with the whitelist expression parser) and a
``measure`` (an analysis of the circuit: AC gain, slope, poles, corner, DC
voltage).  Both are computed from the netlist, never typed in, and both are
judged against the target's bounds.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from circuitlab.analysis.results_export import dataframe, exact_csv_text, json_safe, write_csv
from circuitlab.data_classes import dataclass
from circuitlab.design.targets import Measure, Spec, Target
from circuitlab.errors import AnalysisError, CircuitlabError, DesignError
from circuitlab.halfpower import HalfPowerPoints

__all__ = ["TargetResult", "SpecReport", "evaluate_spec", "measure", "poles_hz", "stage_poles", "bisect_root",
           "SpecDesign"]


class SpecDesign(Protocol):
    """What evaluating a ``[spec]`` reads of a :class:`circuitlab.design.Design`.

    A protocol, so that this module does not import :mod:`circuitlab.design.model`,
    whose :meth:`~circuitlab.design.Design.evaluate_spec` calls it.
    """

    name: str
    source: Path
    io: Any
    spec: Spec

    def formula_environment(self) -> dict[str, Any]:
        """Names a spec formula may use: ``.param`` names and element paths (elements win)."""

    def linear_circuit(self, *, conducting_precision: bool = True) -> Any:
        """The circuit up to the rectifiers (:meth:`circuitlab.design.Design.linear_circuit`).

        Parameters
        ----------
        conducting_precision
            Short a precision rectifier's diode (its loop closed).
        """


@dataclass(frozen=True)
class TargetResult:
    """A target with its computed values.

    Attributes
    ----------
    target
        The specification target.
    formula_value
        Value of the closed form (``None`` without a formula).
    measured_value
        Value of the measurement (``None`` without a measure, NaN when it failed).
    error
        Why the measurement failed, if it did.
    definition
        How the measurement was taken, where it has a reference (a corner:
        ``3.01 dB below the DC gain (0.000 dB)``).
    """

    target: Target
    formula_value: float | None
    measured_value: float | None
    error: str | None = None
    definition: str | None = None

    @property
    def name(self) -> str:
        """Name of the target (its key in ``[spec]``)."""
        return self.target.name

    @property
    def values(self) -> tuple[float, ...]:
        """The computed values: closed form and/or measurement, whichever exist."""
        return tuple(v for v in (self.formula_value, self.measured_value) if v is not None)

    @property
    def value(self) -> float:
        """The value judged first: the measurement if any, else the closed form."""
        return self.measured_value if self.measured_value is not None else self.formula_value  # type: ignore[return-value]

    @property
    def passed(self) -> bool:
        """Whether every computed value lies within the bounds."""
        return all(self.target.accepts(v) for v in self.values)

    @property
    def margin(self) -> float:
        """The smaller margin of the computed values (see :meth:`Target.margin`)."""
        return min(self.target.margin(v) for v in self.values)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary: target, limits, both values, verdict, margin (non-finite numbers as None)."""
        return json_safe({
            "name": self.name,
            "unit": self.target.unit,
            "target": self.target.target,
            "low": self.target.low,
            "high": self.target.high,
            "formula": self.target.formula.text if self.target.formula else None,
            "formula_value": self.formula_value,
            "measure": self.target.measure.kind if self.target.measure else None,
            "measured_value": self.measured_value,
            "definition": self.definition,
            "passed": self.passed,
            "error": self.error,
            "margin": self.margin,
            "note": self.target.note,
        })

    def to_csv(self, path: str | Path | None = None, *, inputs: Sequence[str | Path] = ()) -> str:
        """CSV, one row of the :meth:`to_dict` entries (None as an empty field); atomic, never onto ``inputs``."""
        return write_csv(exact_csv_text(_rows([self])), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(_rows([self]))

    def plot(self, *, ax: Any = None) -> Any:
        """The target's band with its computed values (:func:`~circuitlab.figures.range_bars_figure`)."""
        return _limits_figure([self], ax=ax)


@dataclass(frozen=True)
class SpecReport:
    """All target results of a design."""

    design: str
    results: tuple[TargetResult, ...]

    @property
    def passed(self) -> bool:
        """Whether every target passed."""
        return all(r.passed for r in self.results)

    def __getitem__(self, name: str) -> TargetResult:
        for result in self.results:
            if result.name == name:
                return result
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary: design name, overall verdict and one entry per target."""
        return {"design": self.design, "passed": self.passed, "targets": [r.to_dict() for r in self.results]}

    def to_json(self) -> str:
        """:meth:`to_dict` as indented JSON text."""
        return json.dumps(self.to_dict(), indent=2)

    def to_csv(self, path: str | Path | None = None, *, inputs: Sequence[str | Path] = ()) -> str:
        """CSV, one row per target (:meth:`TargetResult.to_dict`); atomic to ``path``, never onto ``inputs``."""
        return write_csv(exact_csv_text(_rows(self.results)), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(_rows(self.results))

    def plot(self, *, ax: Any = None) -> Any:
        """Every target's band, normalized to it, with its values (:func:`~circuitlab.figures.range_bars_figure`)."""
        return _limits_figure(self.results, ax=ax, title=f"{self.design}: [spec] targets")

    def table(self) -> str:
        """Plain-text table: name, limits, closed form, measured, verdict."""
        rows = [("target", "limits", "formula", "measured", "")]
        for r in self.results:
            rows.append((
                r.name + (f" ({r.target.unit})" if r.target.unit else ""),
                r.target.describe_limits(""),
                "-" if r.formula_value is None else f"{r.formula_value:.5g}",
                "-" if r.measured_value is None else f"{r.measured_value:.5g}",
                "ok" if r.passed else "MISSED",
            ))
        widths = [max(len(row[i]) for row in rows) for i in range(5)]
        return "\n".join("  ".join(cell.ljust(w) for cell, w in zip(row, widths)).rstrip() for row in rows)


def _rows(results: Sequence[TargetResult]) -> dict[str, list[Any]]:
    dicts = [result.to_dict() for result in results]
    return {name: [entry[name] for entry in dicts] for name in (dicts[0] if dicts else {})}


def _limits_figure(results: Sequence[TargetResult], *, ax: Any = None, title: str | None = None) -> Any:
    """Each target's band drawn from -1 (low) to +1 (high) with its values placed on that scale."""
    from circuitlab.figures import range_bars_figure

    def place(result: TargetResult, value: float) -> float:
        target = result.target
        low, high = target.low, target.high
        if low is None or high is None or not high > low:
            return math.nan
        return 2 * (value - low) / (high - low) - 1

    banded = [r.target.low is not None and r.target.high is not None for r in results]
    figure = range_bars_figure([r.name for r in results], [-1.0 if b else math.nan for b in banded],
                               [1.0 if b else math.nan for b in banded],
                               xlabel="value across the band (-1: low bound, +1: high bound)",
                               title=title, reference=0.0, ax=ax)
    axes = figure.axes[0]
    for row, result in zip(range(len(results) - 1, -1, -1), results):
        for value, marker in ((result.formula_value, "s"), (result.measured_value, "o")):
            if value is not None and math.isfinite(place(result, value)):
                axes.plot([place(result, value)], [row], marker, color="black" if result.passed else "C3")
    return figure


def evaluate_spec(design: SpecDesign) -> SpecReport:
    """Compute every target of ``design`` (closed form and measurement).

    Parameters
    ----------
    design
        The design; formulas are evaluated with its element and ``.param``
        values (:meth:`~circuitlab.design.Design.formula_environment`).

    Returns
    -------
    SpecReport
        A measurement that fails records NaN and the error message in its
        result instead of raising.

    Raises
    ------
    circuitlab.errors.DesignError
        When a formula cannot be evaluated.
    """
    env = design.formula_environment()
    results = []
    for target in design.spec.targets:
        formula_value = None
        if target.formula is not None:
            try:
                formula_value = float(target.formula.evaluate(env))
            except Exception as error:  # a formula that cannot be evaluated is a design error
                raise DesignError(f"formula {target.formula.text!r} cannot be evaluated: {error}",
                                  source=str(design.source), element=f"[spec.{target.name}]") from None
        measured, problem, definition = None, None, None
        if target.measure is not None:
            try:
                spec = target.measure
                if spec.kind == "corner" and design.io.input is not None:  # a corner says its reference level
                    measured, definition = _corner(design, spec.node, spec.options.get("edge", "low"),
                                                   ideal=spec.ideal_opamps,
                                                   reference=spec.options.get("reference", "peak"))
                else:
                    measured = measure(design, spec, target=target)
            except CircuitlabError as error:
                measured, problem = float("nan"), str(error)
        results.append(TargetResult(target, formula_value, measured, problem, definition))
    return SpecReport(design.name, tuple(results))


# ---------------------------------------------------------------- measuring
def _ac(design: SpecDesign, node: str, frequencies: Any, *, ideal: bool) -> np.ndarray:
    from circuitlab.analysis.ac import ac_analysis

    result = ac_analysis(design.linear_circuit(), node=node, source=design.io.input,
                         frequencies=np.atleast_1d(np.asarray(frequencies, dtype=float)), ideal_opamps=ideal)
    return result.response


def _db(response: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore"):
        return 20 * np.log10(np.abs(response))


def _raw_poles(design: SpecDesign, node: str, ideal_opamps: bool) -> list[complex]:
    from circuitlab.analysis.linear import prepare, transfer_function_zpk

    flat = prepare(design.linear_circuit(), ideal_opamps=ideal_opamps)
    zeros, poles, _gain = transfer_function_zpk(flat, node, source=design.io.input)
    # a mode the output cannot see (e.g. the envelope RC once the rectifier is opened) shows up
    # as a pole cancelled by an equal zero: drop such pairs
    return _without(list(poles), list(zeros))


def _without(poles: list[complex], others: list[complex]) -> list[complex]:
    remaining = list(others)
    kept = []
    for pole in poles:
        match = next((i for i, z in enumerate(remaining) if abs(z - pole) <= 1e-6 * max(abs(pole), 1.0)), None)
        if match is None:
            kept.append(pole)
        else:
            remaining.pop(match)
    return kept


def _describe(poles: list[complex]) -> list[tuple[float, float, bool]]:
    result = []
    for pole in poles:
        magnitude = abs(pole)
        if magnitude == 0:
            continue
        is_complex = abs(pole.imag) > 1e-6 * magnitude
        if is_complex and pole.imag < 0:
            continue
        result.append((magnitude / (2 * math.pi), -pole.real / magnitude, is_complex))
    return sorted(result)


def poles_hz(design: SpecDesign, node: str, *, ideal_opamps: bool = True) -> list[tuple[float, float, bool]]:
    """Poles of V(node)/input as ``(natural frequency Hz, damping ζ, is_complex)``, one per pair.

    Parameters
    ----------
    design
        The design (its linear circuit, from ``[io] input``).
    node
        Output node.
    ideal_opamps
        Take the poles with ideal op-amps (the passive network's).

    Examples
    --------
    The slip stage of thesis §4.4.2: the Sallen-Key pair (f2 = 670.2 Hz, ζ = 0.505) and the
    C1/R1 pole (fc1 = 1/(2π·R1·C1) = 1061 Hz):

    >>> from circuitlab.design import load_design
    >>> poles = poles_hz(load_design("designs/slip_stage"), "out")
    >>> [(round(float(f), 1), round(float(zeta), 3), bool(pair)) for f, zeta, pair in poles]
    [(670.2, 0.505, True), (1061.0, 1.0, False)]
    """
    return _describe(_raw_poles(design, node, ideal_opamps))


def stage_poles(design: SpecDesign, node: str, after: str, *, ideal_opamps: bool = True) -> list[complex]:
    """Poles (rad/s) of V(node)/input that V(after)/input lacks: those of the stages in between.

    Parameters
    ----------
    design
        The design.
    node, after
        Output node of the stages, and the node before them.
    ideal_opamps
        Take the poles with ideal op-amps.

    Examples
    --------
    The stages between ``n1`` and ``out`` of the slip stage hold the Sallen-Key pair (f2, §4.4.2):

    >>> from circuitlab.design import load_design
    >>> poles = stage_poles(load_design("designs/slip_stage"), "out", "n1")
    >>> [round(float(abs(p)) / (2 * math.pi), 1) for p in poles]
    [670.2, 670.2]
    """
    return _without(_raw_poles(design, node, ideal_opamps), _raw_poles(design, after, ideal_opamps))


def _section(poles: list[complex], node: str, after: str) -> tuple[float, float]:
    """(natural frequency Hz, damping) of a first- or second-order section."""
    if len(poles) == 1:
        return abs(poles[0]) / (2 * math.pi), 1.0
    if len(poles) != 2:
        raise AnalysisError(f"the stages between V({after}) and V({node}) have {len(poles)} poles, "
                            "not a first- or second-order section")
    product = (poles[0] * poles[1]).real
    omega = math.sqrt(abs(product))
    return omega / (2 * math.pi), float(-(poles[0] + poles[1]).real / (2 * omega))


def _nearest(candidates: list[tuple[float, float, bool]], near: float | None) -> tuple[float, float, bool]:
    if near is None:
        return candidates[0]
    return min(candidates, key=lambda c: abs(math.log(c[0] / near)))


def measure(design: SpecDesign, spec: Measure, *, target: Target | None = None) -> float:
    """Evaluate one measurement on ``design`` (see ``designs/README.md`` for the kinds).

    Parameters
    ----------
    design
        The design.
    spec
        The ``measure = {kind = ..., ...}`` table of a target.
    target
        The target being measured (some kinds use its value as a search hint).

    Returns
    -------
    float
        The measured value in the target's unit.
    """
    kind, node, options = spec.kind, spec.node, spec.options
    ideal = spec.ideal_opamps
    if kind in ("gain", "gain_db", "slope", "corner", "attenuation_db") and design.io.input is None:
        raise DesignError(f"measure {kind!r} needs [io] input (an AC source)", source=str(design.source))
    if kind == "gain":
        return float(np.abs(_ac(design, node, options["at_hz"], ideal=ideal))[0])
    if kind == "gain_db":
        return float(_db(_ac(design, node, options["at_hz"], ideal=ideal))[0])
    if kind == "slope":
        f1, f2 = options["from_hz"], options["to_hz"]
        db = _db(_ac(design, node, [f1, f2], ideal=ideal))
        return float((db[1] - db[0]) / math.log10(f2 / f1))
    if kind in ("pole", "zeta") and "after" in options:
        frequency, zeta = _section(stage_poles(design, node, options["after"], ideal_opamps=ideal),
                                   node, options["after"])
        return float(frequency if kind == "pole" else zeta)
    if kind in ("pole", "zeta"):
        candidates = poles_hz(design, node, ideal_opamps=ideal)
        wanted = options.get("pole", "any") if kind == "pole" else "complex"
        if wanted != "any":
            candidates = [c for c in candidates if c[2] == (wanted == "complex")]
        if not candidates:
            raise AnalysisError(f"V({node}) has no {'' if wanted == 'any' else wanted + ' '}pole to measure")
        near = options.get("near_hz")
        if near is None and kind == "pole" and target is not None and target.target is not None:
            near = target.target
        frequency, zeta, _ = _nearest(candidates, near)
        return float(frequency if kind == "pole" else zeta)
    if kind == "corner":
        return _corner(design, node, options.get("edge", "low"), ideal=ideal,
                       reference=options.get("reference", "peak"))[0]
    if kind == "attenuation_db":
        at = options["at_hz"]
        reference = _passband_db(design, node, at, ideal=ideal)
        return float(reference - _db(_ac(design, node, at, ideal=ideal))[0])
    if kind == "dc":
        return float(_dc(design, node, options.get("values", {}), ideal=ideal))
    if kind == "dc_slope":
        base = dict(options.get("values", {}))
        low = _dc(design, node, {**base, options["param"]: options["from"]}, ideal=ideal)
        high = _dc(design, node, {**base, options["param"]: options["to"]}, ideal=ideal)
        return float((high - low) / (options["to"] - options["from"]))
    raise DesignError(f"unknown measure kind {kind!r}")  # pragma: no cover - validated on load


def _dc(design: SpecDesign, node: str, values: Mapping[str, float], *, ideal: bool) -> float:
    from circuitlab.analysis.linear import ideal_opamp_circuit
    from circuitlab.analysis.op import operating_point

    circuit = design.linear_circuit()
    if ideal:
        circuit = ideal_opamp_circuit(circuit)
    return float(operating_point(circuit, values=dict(values) or None).voltage(node))


def _passband_db(design: SpecDesign, node: str, at_hz: float, *, ideal: bool) -> float:
    """Largest gain over the band of interest (or 1 Hz .. at_hz), dB."""
    from circuitlab.analysis.ac import frequency_grid

    band = design.spec.band_hz
    low, high = (band if band is not None else (1.0, at_hz))
    grid = frequency_grid(max(low, 1e-3), high, 100)
    return float(np.max(_db(_ac(design, node, grid, ideal=ideal))))


def _corner_points(design: SpecDesign, node: str, *, ideal: bool, reference: str = "peak") -> HalfPowerPoints:
    """The −3 dB points of ``V(node)`` on 1 Hz .. 10 MHz (:mod:`circuitlab.halfpower`).

    The level is 3.0103 dB below the DC gain when the circuit passes DC, else
    below the pass-band peak of the response itself over the design's band of interest
    (``[spec] band_hz``, else the whole grid; ``reference="peak"``) or
    of the same circuit with ideal op-amps (``"ideal_peak"``: the nominal
    pass-band gain, as a datasheet or the thesis quotes it).
    """
    from circuitlab.analysis.ac import ac_analysis, frequency_grid

    grid = frequency_grid(1.0, 1e7, 100)

    def response(ideal_opamps: bool):
        return ac_analysis(design.linear_circuit(), node=node, source=design.io.input, frequencies=grid,
                           ideal_opamps=ideal_opamps)

    passband = response(True).passband_db() if reference == "ideal_peak" and not ideal else None
    # "peak": the peak over the design's band of interest, when it has one
    band = design.spec.band_hz if reference != "ideal_peak" else None
    points = response(ideal).half_power_points(passband_db=passband, band=band)
    if passband is not None and points.reference == "passband":
        points = replace(points, reference="ideal_passband")
    return points


def _corner(design: SpecDesign, node: str, edge: str, *, ideal: bool, reference: str = "peak") -> tuple[float, str]:
    """The lowest (``edge="low"``) or highest −3 dB frequency and the level it is measured at."""
    points = _corner_points(design, node, ideal=ideal, reference=reference)
    if not points.frequencies.size:
        raise AnalysisError(f"V({node}) has no {edge} -3 dB corner between 1 Hz and 10 MHz "
                            f"({points.describe()})")
    frequency = points.frequencies[0] if edge == "low" else points.frequencies[-1]
    return float(frequency), points.describe()


def bisect_root(function, low: float, high: float, *, xtol: float = 1e-12, iterations: int = 200) -> float:
    """Root of ``function`` in ``[low, high]`` by bisection (the signs at the ends must differ).

    Bisection rather than scipy.optimize, which costs a second to import.

    Parameters
    ----------
    function
        Scalar function of one float.
    low, high
        Interval ends.
    xtol
        Stop when the bracket is narrower than this (absolute).
    iterations
        Largest number of halvings.

    Examples
    --------
    >>> round(bisect_root(lambda x: x * x - 2.0, 0.0, 2.0), 9)
    1.414213562
    """
    f_low = function(low)
    if f_low == 0:
        return low
    f_high = function(high)
    if f_high == 0:
        return high
    if (f_low > 0) == (f_high > 0):
        raise AnalysisError("bisection needs a sign change between the interval ends")
    for _ in range(iterations):
        middle = 0.5 * (low + high)
        f_middle = function(middle)
        if f_middle == 0 or high - low < xtol:
            return middle
        if (f_middle > 0) == (f_low > 0):
            low, f_low = middle, f_middle
        else:
            high = middle
    return 0.5 * (low + high)
