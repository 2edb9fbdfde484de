"""``.meas`` measurements on the AC, DC-sweep and transient results of a netlist.

:func:`measure` runs the analyses a netlist's ``.meas`` cards name (from its
``.ac``, ``.dc`` and ``.tran`` cards), once per ``.step`` combination, and
evaluates each card as ngspice 39 does: values between points are linearly
interpolated on the analysis scale (time, frequency or swept value),
``rise``/``fall``/``cross=n`` count crossings of the level, ``avg`` and ``rms``
integrate by the trapezoidal rule over ``from``..``to``.

Examples
--------
>>> from circuitlab.netlist.circuit import Circuit
>>> rc = Circuit.from_spice("rc\\nV1 in 0 ac 1\\nR1 in out 1k\\nC1 out 0 100n\\n"
...                         ".ac dec 100 10 1meg\\n.meas ac fc when vdb(out)=-3.0103\\n")
>>> result = measure(rc)[0]
>>> result.name, round(result.value, 1)   # 1 / (2 pi R C) = 1591.5 Hz
('fc', 1591.5)
"""

from __future__ import annotations

import itertools
import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import field
from typing import Any

import numpy as np

from circuitlab.analysis.results_export import dataframe, exact_csv_text, json_safe, write_csv
from circuitlab.budgets import require
from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError, CircuitlabError
from circuitlab.netlist.directives import Ac, Dc, Measure, Step, Tran, directive_cards

__all__ = ["MeasurementResult", "measure", "evaluate_measure"]

_SIGNAL_RE = re.compile(r"^(v|vdb|vm|vp|vr|vi|i)\(\s*([^,()\s]+)\s*(?:,\s*([^,()\s]+)\s*)?\)$", re.IGNORECASE)
_AC_FORMS = {
    "vdb": lambda z: 20.0 * np.log10(np.abs(z)),
    "vm": np.abs,
    "vp": np.angle,  # radians, as ngspice prints vp()
    "vr": np.real,
    "vi": np.imag,
}


@dataclass(frozen=True)
class MeasurementResult:
    """One evaluated ``.meas`` card.

    Attributes
    ----------
    name
        The measurement's name.
    value
        The measured value (scale units for ``when`` and ``trig``: s, Hz or the
        swept quantity; signal units otherwise), NaN when it failed.
    analysis
        ``"ac"``, ``"dc"`` or ``"tran"``.
    card
        The typed ``.meas`` card (text and origin).
    step
        ``(parameter, value)`` pairs of the ``.step`` combination, empty without ``.step``.
    failure
        Why the measurement failed (e.g. the level is never crossed), else None.
    """

    name: str
    value: float
    analysis: str
    card: Measure = field(repr=False)
    step: tuple[tuple[str, float], ...] = ()
    failure: str | None = None

    @property
    def failed(self) -> bool:
        """Whether the measurement has no value (ngspice prints ``failed``)."""
        return self.failure is not None

    def line(self) -> str:
        """``name = value`` as ngspice prints it (``name = failed (why)`` when it failed)."""
        step = "".join(f" {name}={value:g}" for name, value in self.step)
        shown = f"failed ({self.failure})" if self.failed else f"{self.value:.6e}"
        return f"{self.name:<20}=  {shown}" + (f"   (.step{step})" if step else "")

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary: ``name``, ``value`` (None if failed), ``analysis``, ``card``, ``step``, ``failure``."""
        return json_safe({"name": self.name, "value": self.value, "analysis": self.analysis,
                          "card": self.card.text, "step": {name: value for name, value in self.step},
                          "failure": self.failure})

    def _columns(self) -> dict[str, list[Any]]:
        columns: dict[str, list[Any]] = {"name": [self.name], "analysis": [self.analysis], "value": [self.value]}
        columns.update({f"step_{name}": [value] for name, value in self.step})
        columns["failure"] = [self.failure]
        return columns

    def to_csv(self, path: str | os.PathLike[str] | None = None, *,
               inputs: Sequence[str | os.PathLike[str]] = ()) -> str:
        """CSV ``name,analysis,value,step_<parameter>...,failure`` (NaN if failed); atomic, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())


def _signals(card: Measure) -> list[str]:
    return [s for s in (card.signal, card.when_signal, card.target) if s]


def _parse_signal(signal: str, card: Measure) -> tuple[str, str, str | None]:
    match = _SIGNAL_RE.match(signal)
    if match is None:
        raise AnalysisError(f"cannot read the signal {signal!r} (use v(node), v(a,b), i(V1); in AC "
                            "vdb(), vm(), vp(), vr(), vi())", **card.where())
    form, node, reference = match.group(1).lower(), match.group(2), match.group(3)
    if card.analysis == "ac" and form in ("v", "i"):
        raise AnalysisError(f"{signal!r}: an AC measurement needs vdb(), vm(), vp(), vr() or vi() "
                            "of a node voltage", **card.where())
    if card.analysis != "ac" and form not in ("v", "i"):
        raise AnalysisError(f"{signal!r}: {form}() is for AC measurements; use v(node)", **card.where())
    if form == "i" and reference is not None:
        raise AnalysisError(f"{signal!r}: i() takes one element name", **card.where())
    return form, node, reference


def _crossings(scale: np.ndarray, values: np.ndarray, level: float, edge: str) -> np.ndarray:
    """Scale points where ``values`` crosses ``level`` upwards (rise), downwards (fall) or either."""
    offset = values - level
    before, after = offset[:-1], offset[1:]
    up = (before < 0) & (after >= 0)
    down = (before > 0) & (after <= 0)
    chosen = up if edge == "rise" else down if edge == "fall" else up | down
    index = np.flatnonzero(chosen)
    x0, x1, y0, y1 = scale[index], scale[index + 1], before[index], after[index]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(y1 == y0, x1, x0 + (x1 - x0) * (-y0) / (y1 - y0))


def _nth(found: np.ndarray, crossing: tuple[str, int], what: str) -> float:
    edge, count = crossing
    if found.size == 0 or count > found.size:
        raise _Failed(f"{what} has {found.size} {edge} crossing(s) of the level, "
                      f"the card asks for {'the last' if count < 0 else f'number {count}'}")
    return float(found[-1] if count < 0 else found[count - 1])


class _Failed(Exception):
    """A measurement without a value (no crossing, window outside the results)."""


def _window(scale: np.ndarray, values: np.ndarray, start: float | None, stop: float | None):
    """``scale`` and ``values`` from ``start`` to ``stop``, interpolated end points included."""
    low = scale[0] if start is None else start
    high = scale[-1] if stop is None else stop
    # from=/to= within 1e-12 (relative) of the results' ends count as on them: the written
    # number and the analysis' own end point may differ by rounding
    if low > high or low < scale[0] - 1e-12 * abs(scale[0]) or high > scale[-1] * (1 + 1e-12) + 1e-300:
        raise _Failed(f"the window from={low:g} to={high:g} is outside the results "
                      f"({scale[0]:g} to {scale[-1]:g})")
    inside = (scale > low) & (scale < high)
    x = np.concatenate([[low], scale[inside], [high]])
    y = np.concatenate([[np.interp(low, scale, values)], values[inside], [np.interp(high, scale, values)]])
    return x, y, inside


def evaluate_measure(card: Measure, scale: np.ndarray, vectors: Mapping[str, np.ndarray]) -> float:
    """The value of one ``.meas`` card on result vectors.

    Parameters
    ----------
    card
        The typed ``.meas`` card.
    scale
        The analysis scale (time, frequency or swept value), increasing.
    vectors
        Signal text as written in the card (lower case) -> real values on ``scale``.

    Returns
    -------
    float
        The measured value.

    Raises
    ------
    ValueError
        (a private subclass) when the measurement fails, e.g. the level is never crossed.
    """
    if card.kind == "find" and card.at is not None:
        if not scale[0] <= card.at <= scale[-1]:
            raise _Failed(f"at={card.at:g} is outside the results ({scale[0]:g} to {scale[-1]:g})")
        return float(np.interp(card.at, scale, vectors[card.signal]))
    if card.kind == "find":  # find SIGNAL when SIGNAL2=LEVEL
        where = _nth(_crossings(scale, vectors[card.when_signal], card.level, card.crossing[0]),
                     card.crossing, card.when_signal)
        return float(np.interp(where, scale, vectors[card.signal]))
    if card.kind == "when":
        x, y, _ = _window(scale, vectors[card.signal], card.start, card.stop)
        return _nth(_crossings(x, y, card.level, card.crossing[0]), card.crossing, card.signal)
    if card.kind == "trig":
        trig = _nth(_crossings(scale, vectors[card.signal], card.level, card.crossing[0]),
                    card.crossing, card.signal)
        targ = _nth(_crossings(scale, vectors[card.target], card.target_level, card.target_crossing[0]),
                    card.target_crossing, card.target)
        return targ - trig
    x, y, inside = _window(scale, vectors[card.signal], card.start, card.stop)
    if card.kind in ("max", "min", "pp"):
        low, high = x[0], x[-1]
        closed = (scale >= low) & (scale <= high)  # as ngspice: the result points in the window
        points = vectors[card.signal][closed] if closed.any() else y
        if card.kind == "max":
            return float(points.max())
        if card.kind == "min":
            return float(points.min())
        return float(points.max() - points.min())
    span = x[-1] - x[0]
    if span <= 0:
        raise _Failed("from= and to= give an empty window")
    if card.kind == "avg":
        return float(np.trapezoid(y, x) / span)
    return float(math.sqrt(np.trapezoid(y * y, x) / span))


def _analysis_vectors(circuit: Any, analysis: str, cards: Sequence[Measure], values: Mapping[str, Any],
                      env: Mapping[str, Any]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Run the netlist's ``.ac``/``.dc``/``.tran`` card and return its scale and the measured vectors."""
    wanted = {signal for card in cards for signal in _signals(card)}
    parsed = {signal: _parse_signal(signal, next(c for c in cards if signal in _signals(c)))
              for signal in wanted}
    kind = {"ac": Ac, "dc": Dc, "tran": Tran}[analysis]
    found = [card for card in directive_cards(circuit) if isinstance(card, kind)]
    if not found:
        raise AnalysisError(f".meas {analysis} needs a .{analysis} card in the netlist", **cards[0].where())
    analysis_card = found[0]
    vectors: dict[str, np.ndarray] = {}
    if analysis == "ac":
        from circuitlab.analysis.ac import ac_analysis

        frequencies = analysis_card.frequencies(env)
        responses: dict[tuple[str, str | None], np.ndarray] = {}
        for signal, (form, node, reference) in parsed.items():
            key = (node, reference)
            if key not in responses:
                responses[key] = ac_analysis(circuit, node=node, reference=reference,
                                             frequencies=frequencies, values=values or None).response
            vectors[signal] = _AC_FORMS[form](responses[key])
        return frequencies, vectors
    keys = {}
    for signal, (form, node, reference) in parsed.items():
        keys[signal] = [f"{form}({node})"] + ([f"v({reference})"] if reference else [])
    nodes = sorted({key for group in keys.values() for key in group})
    if analysis == "tran":
        from circuitlab.analysis.tran import transient

        result = transient(circuit, nodes=nodes, values=values or None)
        scale, table = result.time, result
    else:
        from circuitlab.analysis.dc_sweep import dc_sweep

        if len(analysis_card.sweeps) != 1:
            raise AnalysisError(".meas dc reads a .dc card with one swept source", **analysis_card.where())
        sweep = analysis_card.sweeps[0]
        swept = sweep.values(env)
        result = dc_sweep(circuit, sweep=(sweep.source, swept), nodes=nodes, values=values or None)
        order = np.argsort(swept, kind="stable")
        scale = swept[order]
        table = {key: np.asarray(result.signals[key])[order] for key in result.signals}
    for signal, group in keys.items():
        vector = np.asarray(table[group[0]], dtype=float)
        if len(group) > 1:
            vector = vector - np.asarray(table[group[1]], dtype=float)
        vectors[signal] = vector
    return np.asarray(scale, dtype=float), vectors


def measure(circuit: Any, *, values: Mapping[str, Any] | None = None) -> tuple[MeasurementResult, ...]:
    """Evaluate the ``.meas`` cards of ``circuit`` (once per ``.step`` combination).

    Parameters
    ----------
    circuit
        A :class:`~circuitlab.netlist.circuit.Circuit` with ``.meas`` cards and the
        ``.ac``, ``.dc`` or ``.tran`` cards they name.
    values
        Element or ``.param`` substitutions held for every step.

    Returns
    -------
    tuple of MeasurementResult
        In card order, step by step (the first ``.step`` card varies slowest).

    Raises
    ------
    AnalysisError
        At the ``.meas`` card, for a missing analysis card or a signal that
        cannot be read; a failed measurement is a result with ``failure`` set.
    """
    from circuitlab.analysis.nonlinear import circuit_env
    from circuitlab.analysis.sweep import SweepAxis

    cards = directive_cards(circuit)
    measures = [card for card in cards if isinstance(card, Measure)]
    if not measures:
        raise AnalysisError("the netlist has no .meas cards", source=getattr(circuit, "source", None))
    axes = [SweepAxis(card.parameter, np.array(card.values)) for card in cards if isinstance(card, Step)]
    if len({axis.name.lower() for axis in axes}) != len(axes):
        raise AnalysisError("each parameter may be stepped by one .step card only",
                            source=getattr(circuit, "source", None))
    require("sweep_points", math.prod(axis.values.size for axis in axes), "the .step combinations",
            source=getattr(circuit, "source", None))
    results: list[MeasurementResult] = []
    for combination in itertools.product(*(axis.values.tolist() for axis in axes)):
        step = tuple((axis.name, float(value)) for axis, value in zip(axes, combination))
        substitutions = {**(values or {}), **dict(step)}
        stepped = circuit.with_values(substitutions) if substitutions else circuit
        env = circuit_env(stepped)
        by_analysis: dict[str, tuple[np.ndarray, dict[str, np.ndarray]]] = {}
        for card in measures:
            if card.analysis not in by_analysis:
                group = [c for c in measures if c.analysis == card.analysis]
                try:
                    by_analysis[card.analysis] = _analysis_vectors(stepped, card.analysis, group, {}, env)
                except CircuitlabError as error:
                    raise error.located(**card.where()) from None
            scale, vectors = by_analysis[card.analysis]
            try:
                value, failure = evaluate_measure(card, scale, vectors), None
            except _Failed as why:
                value, failure = math.nan, str(why)
            results.append(MeasurementResult(card.name, value, card.analysis, card, step, failure))
    return tuple(results)
