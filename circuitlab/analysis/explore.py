"""Resistor-choice explorer: rank E-series values by an explicit figure of merit.

Two problems of the thesis are covered.

Wheatstone-bridge resistance ``Rw`` of the FSR force channel (§2.3.3, Fig. 2.10)
--------------------------------------------------------------------------------
The output of the bridge plus difference amplifier is
``Vout(F) = c(Rw)/(Rw + R_FSR(F)) − d`` with ``R_FSR = 10**(a·log10(F) + b)``
(eq. 2.1-2.2) and, for the equal-arm bridge of the thesis, ``c = −G·Vs·Rw``
(derived symbolically by :func:`circuitlab.sensors.fsr.derive_bridge_constants`).
``Vout`` is monotonic in ``F``, so the output span of a force band
``[F1, F2]`` is ``|Vout(F2) − Vout(F1)|`` = the integral of the sensitivity
``|dVout/dF|`` over the band = (number of ADC codes the band gets) × LSB.

Figure of merit ``"span"`` (the default)::

    FOM(Rw) = min_k |Vout(F_hi,k; Rw) − Vout(F_lo,k; Rw)|        (volts)

over a set of force bands, by default the *low-force band*
``[F_low, F_split]`` and the *high-force band* ``[F_split, F_high]`` with
``F_split = 3 N`` (the force above which the thesis says a large ``Rw`` "loses
resolution").  A large ``Rw`` gives a large low-force span (sensitivity at low
force) and a small high-force span; a small ``Rw`` the opposite; the value
that maximizes the smaller of the two is the balanced trade-off the thesis
describes for 2.2 kΩ.  Bigger is better.

Figure of merit ``"resolution"``::

    FOM(Rw) = −LSB / min_{F in [F_low, F_high]} |dVout/dF|        (newtons, negated)

the worst force resolution over the range for an ADC step ``LSB`` (the
minimum of the sensitivity lies at an end of the range because the sensitivity
of the power law is unimodal in ``F``; it is nevertheless searched on a dense
logarithmic force grid).  Bigger (less negative) is better.

Both are reported for every candidate together with the low-force
sensitivity ``|dVout/dF|`` at ``F_low`` and the spans of the thesis' example
sub-ranges 4-6 N and 6-8 N.  The ranking does not depend on the supply (all
voltages scale with ``G·Vs``); the absolute numbers do, so the bridge model
used is part of the result (:class:`BridgeLaw`).

Filter stages
-------------
:func:`explore_highpass_rc` (``fc = 1/(2π·R·C)``) and
:func:`explore_sallen_key` (unity-gain equal-C Sallen-Key high-pass,
``f0 = 1/(2π·C·sqrt(R2·R3))``, ``ζ = sqrt(R2/R3)``; R2 is the feedback
resistor to the output, R3 the resistor to ground) search every pair of
series values at once (numpy broadcasting) and rank the choices by the
relative error ``sqrt(Σ_q (q/q_target − 1)²)`` over the targeted quantities
``q``.  Each candidate reports its normalized sensitivities
``S^q_x = ∂ln q/∂ln x`` and the spread of each quantity under the declared
tolerances: exact worst case over all tolerance corners and a statistical
1-σ from the sensitivities, assuming uniformly distributed values
(σ_x = tol_x/√3).
"""

from __future__ import annotations

import csv
import io
import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from circuitlab.errors import AnalysisError
from circuitlab.values import E_SERIES, format_engineering, series_values

__all__ = [
    "DEFAULT_FORCE_RANGE",
    "DEFAULT_SPLIT_FORCE",
    "THESIS_SUBRANGES",
    "BridgeLaw",
    "RwCandidate",
    "RwExploration",
    "explore_rw",
    "FilterCandidate",
    "FilterExploration",
    "explore_highpass_rc",
    "explore_sallen_key",
    "highpass_rc_cutoff",
    "sallen_key_highpass",
]

#: Force range of the thesis' Rw discussion ("up to 10 N"), N.
DEFAULT_FORCE_RANGE = (0.2, 10.0)
#: Force separating the low- and high-force bands of the default figure of merit, N.
DEFAULT_SPLIT_FORCE = 3.0
#: The thesis' example high-force sub-ranges (§2.3.3), N.
THESIS_SUBRANGES = ((4.0, 6.0), (6.0, 8.0))

FigureOfMerit = Literal["span", "resolution"]
_FOMS = ("span", "resolution")


def _check_series(name: str) -> str:
    key = str(name).upper()
    if key not in E_SERIES:
        raise AnalysisError(f"unknown E-series {name!r} (known: {', '.join(E_SERIES)})")
    return key


def _check_range(value: Sequence[float], what: str, unit: str) -> tuple[float, float]:
    try:
        low, high = (float(x) for x in value)
    except (TypeError, ValueError):
        raise AnalysisError(f"{what} must be a pair (low, high), got {value!r}") from None
    if not (math.isfinite(low) and math.isfinite(high) and 0.0 < low < high):
        raise AnalysisError(f"{what} must satisfy 0 < low < high (in {unit}), got {value!r}")
    return low, high


# ---------------------------------------------------------------------------
# Bridge model
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class BridgeLaw:
    """``Vout(F, Rw)`` of the equal-arm FSR bridge and an ideal difference amplifier.

    ``Vout = c1·Rw/(Rw + R_FSR(F)) − d`` where ``c1 = c/Rw`` and ``d`` come from
    :func:`circuitlab.sensors.fsr.bridge_constants` (``c1 = −G·Vs`` for the
    FSR between supply and sense node, ``d = −G·Vs/2 − V_offset``).

    Attributes
    ----------
    a, b
        FSR power law ``R = 10**(a·log10(F) + b)`` (``a < 0``).
    supply
        Bridge supply ``Vs``, V.
    gain
        Difference-amplifier gain ``G``.
    output_offset
        Voltage at the amplifier's reference pin, V (shifts ``Vout`` only).
    topology
        ``"fsr_top"`` or ``"fsr_bottom"`` (see
        :func:`circuitlab.sensors.fsr.derive_bridge_constants`).
    source
        Where the numbers come from, one line (shown in reports).
    """

    a: float
    b: float
    supply: float
    gain: float = 2.0
    output_offset: float = 0.0
    topology: str = "fsr_top"
    source: str = ""

    def __post_init__(self) -> None:
        for name in ("a", "b", "supply", "gain", "output_offset"):
            if not math.isfinite(float(getattr(self, name))):
                raise AnalysisError(f"BridgeLaw.{name} must be finite")
        if self.supply <= 0 or self.gain <= 0:
            raise AnalysisError("BridgeLaw needs supply > 0 and gain > 0")

    @classmethod
    def from_table_row(
        cls, object_name: str = "tripod (human)", sensor: str = "thumb", *, gain: float = 2.0
    ) -> "BridgeLaw":
        """Bridge law implied by one row of thesis Table 2.2.1.

        The row's ``(a, b)`` are used (its physical ``a < 0`` form), the
        supply is the one implied by its ``c`` (``Vs = |c|/(G·Rw)`` with
        ``Rw = 2.2 kΩ``, see :func:`circuitlab.sensors.fsr.implied_bridge`)
        and the output offset is the one that makes ``d`` consistent with
        equal bridge arms, so that at ``Rw = 2.2 kΩ`` this law reproduces
        the published row exactly.

        Examples
        --------
        >>> law = BridgeLaw.from_table_row()
        >>> round(law.a, 3), round(law.b, 3), round(law.supply, 4), round(law.output_offset, 4)
        (-1.585, 4.267, 1.9414, 1.7806)
        """
        from circuitlab.sensors.fsr import implied_bridge, table_2_2_1

        for row in table_2_2_1():
            if row.object == object_name and row.sensor == sensor:
                break
        else:
            known = "; ".join(f"{r.object}/{r.sensor}" for r in table_2_2_1())
            raise AnalysisError(f"no Table 2.2.1 row {object_name}/{sensor} (known: {known})")
        inference = implied_bridge(row.parameters(), gain=gain)
        physical = inference.physical
        return cls(
            a=physical.a,
            b=physical.b,
            supply=inference.supply,
            gain=float(gain),
            output_offset=inference.output_offset,
            topology=inference.topology,
            source=(
                f"Table 2.2.1 {object_name}/{sensor}: a = {physical.a:.4g}, b = {physical.b:.4g}; "
                f"supply {inference.supply:.4g} V implied by c = {row.c:g} at Rw = 2.2 kΩ and G = {gain:g}; "
                f"output offset {inference.output_offset:.4g} V (equal arms)"
            ),
        )

    def constants(self, rw: Any) -> tuple[np.ndarray, float]:
        """``(c, d)`` of eq. 2.2 for bridge resistance(s) ``rw`` (c has the shape of ``rw``)."""
        from circuitlab.sensors.fsr import bridge_constants

        c_per_ohm, d = bridge_constants(
            self.supply, self.gain, 1.0, topology=self.topology, output_offset=self.output_offset  # type: ignore[arg-type]
        )
        return c_per_ohm * np.asarray(rw, dtype=float), float(d)

    def resistance(self, force: Any) -> np.ndarray:
        """FSR resistance (Ω) at ``force`` (N)."""
        from circuitlab.sensors.fsr import fsr_resistance

        return fsr_resistance(force, self.a, self.b)

    def vout(self, force: Any, rw: Any) -> np.ndarray:
        """``Vout`` (V); ``force`` and ``rw`` broadcast against each other."""
        rw = np.asarray(rw, dtype=float)
        c, d = self.constants(rw)
        return c / (rw + self.resistance(force)) - d

    def sensitivity(self, force: Any, rw: Any) -> np.ndarray:
        """``dVout/dF`` (V/N) = ``−c·a·R/(F·(Rw + R)²)``; broadcasts like :meth:`vout`."""
        force = np.asarray(force, dtype=float)
        rw = np.asarray(rw, dtype=float)
        c, _ = self.constants(rw)
        resistance = self.resistance(force)
        return -c * self.a * resistance / (force * (rw + resistance) ** 2)


class _CircuitLaw:
    """``Vout(F, Rw)`` from DC operating points of a netlist (batched)."""

    def __init__(self, circuit: Any, node: str, force_param: str, rw_param: str, reference: str | None):
        self.circuit = circuit
        self.node = node
        self.force_param = force_param
        self.rw_param = rw_param
        self.reference = reference
        for name in (force_param,):
            if circuit.param(name) is None:
                raise AnalysisError(f"the circuit has no .param {name} (the force parameter)",
                                    source=circuit.source)
        self.source = (f"DC operating points of {circuit.title or 'the circuit'!s}: "
                       f"V({node}) over .param {force_param} and {rw_param}")

    def vout(self, force: Any, rw: Any) -> np.ndarray:
        from circuitlab.analysis.op import operating_point

        force, rw = np.broadcast_arrays(np.asarray(force, dtype=float), np.asarray(rw, dtype=float))
        point = operating_point(self.circuit, values={self.force_param: force.ravel().copy(),
                                                      self.rw_param: rw.ravel().copy()})
        value = np.asarray(point.voltage(self.node, self.reference), dtype=float)
        return value.reshape(force.shape)

    def sensitivity(self, force: Any, rw: Any) -> np.ndarray:
        force = np.asarray(force, dtype=float)
        step = 1e-4
        high = self.vout(force * (1 + step), rw)
        low = self.vout(force * (1 - step), rw)
        return (high - low) / (2 * step * force)


# ---------------------------------------------------------------------------
# Rw exploration
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class RwCandidate:
    """One bridge resistance and its figures.

    Attributes
    ----------
    rw
        Bridge resistance, Ω.
    rank
        1 = best by the exploration's figure of merit.
    fom
        Figure of merit (V for ``"span"``, −N for ``"resolution"``).
    band_spans
        ``|ΔVout|`` over each band of the figure of merit, V.
    low_force_sensitivity
        ``|dVout/dF|`` at the lowest force of the range, V/N.
    subrange_spans
        ``|ΔVout|`` over the thesis' example sub-ranges (4-6 N, 6-8 N), V.
    worst_resolution
        ``LSB / min |dVout/dF|`` over the range, N.
    worst_resolution_force
        Force where that worst resolution occurs, N.
    """

    rw: float
    rank: int
    fom: float
    band_spans: tuple[float, ...]
    low_force_sensitivity: float
    subrange_spans: tuple[float, ...]
    worst_resolution: float
    worst_resolution_force: float

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python form (JSON-ready)."""
        return {
            "rw_ohm": self.rw,
            "rank": self.rank,
            "fom": self.fom,
            "band_spans_v": list(self.band_spans),
            "low_force_sensitivity_v_per_n": self.low_force_sensitivity,
            "subrange_spans_v": list(self.subrange_spans),
            "worst_resolution_n": self.worst_resolution,
            "worst_resolution_force_n": self.worst_resolution_force,
        }


@dataclass(frozen=True)
class RwExploration:
    """Result of :func:`explore_rw`.

    Attributes
    ----------
    candidates
        All candidates, best first.
    series
        E-series searched.
    figure_of_merit
        ``"span"`` or ``"resolution"``.
    definition
        The figure of merit spelled out with the numbers used.
    bands
        Force bands of the span figure of merit, N.
    subranges
        Sub-ranges reported for every candidate (thesis: 4-6 and 6-8 N), N.
    force_range
        ``(F_low, F_high)``, N.
    lsb
        ADC step used for the resolution, V.
    model
        Where ``Vout(F, Rw)`` came from (one line).
    force
        Force grid of :attr:`curves`, N (logarithmic).
    rw_values
        Resistances of the rows of :attr:`curves`, ascending, Ω.
    curves
        ``Vout`` on the grid, shape ``(len(rw_values), len(force))``, V.
    """

    candidates: tuple[RwCandidate, ...]
    series: str
    figure_of_merit: str
    definition: str
    bands: tuple[tuple[float, float], ...]
    subranges: tuple[tuple[float, float], ...]
    force_range: tuple[float, float]
    lsb: float
    model: str
    force: np.ndarray = field(repr=False)
    rw_values: np.ndarray = field(repr=False)
    curves: np.ndarray = field(repr=False)
    _law: Any = field(repr=False, compare=False, default=None)

    @property
    def best(self) -> RwCandidate:
        """The top-ranked candidate."""
        return self.candidates[0]

    def top(self, count: int = 10) -> tuple[RwCandidate, ...]:
        """The ``count`` best candidates."""
        return self.candidates[: int(count)]

    def candidate(self, rw: float) -> RwCandidate:
        """The candidate with resistance ``rw`` (relative tolerance 1e-6)."""
        for item in self.candidates:
            if abs(item.rw - rw) <= 1e-6 * rw:
                return item
        raise AnalysisError(f"Rw = {rw:g} ohm is not a candidate of this exploration "
                            f"(series {self.series}, {len(self.candidates)} values)")

    def evaluate(self, rw: float) -> RwCandidate:
        """Figures of any resistance (not necessarily in the series), rank 0."""
        return _rw_candidates(self._law, np.array([float(rw)]), self.bands, self.subranges,
                              self.force_range, self.lsb, self.figure_of_merit)[0]

    def vout(self, force: Any, rw: Any) -> np.ndarray:
        """``Vout`` of the model used, for any forces and resistances."""
        return self._law.vout(force, rw)

    def to_dict(self, *, top: int | None = None) -> dict[str, Any]:
        """JSON-ready summary (``top`` candidates, default all)."""
        chosen = self.candidates if top is None else self.candidates[:top]
        return {
            "series": self.series,
            "figure_of_merit": self.figure_of_merit,
            "definition": self.definition,
            "bands_n": [list(b) for b in self.bands],
            "subranges_n": [list(b) for b in self.subranges],
            "force_range_n": list(self.force_range),
            "lsb_v": self.lsb,
            "model": self.model,
            "candidates": [c.to_dict() for c in chosen],
        }

    def to_csv(self, path: str | Path | None = None) -> str:
        """One row per candidate, best first; written atomically when ``path`` is given."""
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        band_names = [f"span_{lo:g}_{hi:g}N_v" for lo, hi in self.bands]
        sub_names = [f"span_{lo:g}_{hi:g}N_v" for lo, hi in self.subranges]
        writer.writerow(["rank", "rw_ohm", "fom", *band_names, "sens_low_v_per_n", *sub_names,
                         "worst_resolution_n", "worst_resolution_force_n"])
        for c in self.candidates:
            writer.writerow([c.rank, f"{c.rw:.6g}", f"{c.fom:.6g}", *(f"{x:.6g}" for x in c.band_spans),
                             f"{c.low_force_sensitivity:.6g}", *(f"{x:.6g}" for x in c.subrange_spans),
                             f"{c.worst_resolution:.6g}", f"{c.worst_resolution_force:.6g}"])
        text = buffer.getvalue()
        if path is not None:
            from circuitlab.io.files import atomic_write_text

            atomic_write_text(path, text)
        return text

    def plot(self, ax: Any = None, *, rw: Sequence[float] | None = None, highlight: Sequence[float] = ()) -> Any:
        """``Vout(F)`` for several ``Rw`` (like thesis Fig. 2.10); returns the axes.

        ``rw`` selects the curves (default: the best candidate, and 1 kΩ,
        2.2 kΩ and 30 kΩ of the thesis); ``highlight`` are drawn thicker.
        """
        from circuitlab.report.figures import rw_family_figure

        chosen = list(rw) if rw is not None else sorted({self.best.rw, 1e3, 2.2e3, 30e3})
        figure = rw_family_figure(self, rw=chosen, highlight=tuple(highlight) or (self.best.rw,), ax=ax)
        return ax if ax is not None else figure.axes[0]

    def table(self, count: int = 10) -> str:
        """Fixed-width text table of the ``count`` best candidates."""
        bands = " ".join(f"{f'dV {lo:g}-{hi:g}N':>11}" for lo, hi in self.bands)
        subs = " ".join(f"{f'dV {lo:g}-{hi:g}N':>11}" for lo, hi in self.subranges)
        lines = [f"{'rank':>4} {'Rw':>9} {'FOM':>10} {bands} {'S(Flow)':>9} {subs} {'dF worst':>9}"]
        for c in self.top(count):
            fom = f"{c.fom:.4g} V" if self.figure_of_merit == "span" else f"{-c.fom * 1e3:.3g} mN"
            spans = " ".join(f"{x:>9.3f} V" for x in c.band_spans)
            sub = " ".join(f"{x:>9.3f} V" for x in c.subrange_spans)
            lines.append(f"{c.rank:>4} {format_engineering(c.rw, 'Ω', digits=3):>9} {fom:>10} {spans} "
                         f"{c.low_force_sensitivity:>5.3f} V/N {sub} {c.worst_resolution * 1e3:>6.3g} mN")
        return "\n".join(lines)


def _rw_candidates(
    law: Any,
    rw: np.ndarray,
    bands: Sequence[tuple[float, float]],
    subranges: Sequence[tuple[float, float]],
    force_range: tuple[float, float],
    lsb: float,
    figure_of_merit: str,
) -> list[RwCandidate]:
    rw_column = rw[:, None]
    edges = sorted({f for band in (*bands, *subranges) for f in band} | set(force_range))
    edge_volts = law.vout(np.array(edges)[None, :], rw_column)
    at = {f: edge_volts[:, k] for k, f in enumerate(edges)}
    band_spans = np.stack([np.abs(at[hi] - at[lo]) for lo, hi in bands], axis=1)
    sub_spans = (np.stack([np.abs(at[hi] - at[lo]) for lo, hi in subranges], axis=1)
                 if subranges else np.zeros((rw.size, 0)))
    grid = np.geomspace(force_range[0], force_range[1], 401)
    sensitivity = np.abs(law.sensitivity(grid[None, :], rw_column))
    worst_index = np.argmin(sensitivity, axis=1)
    worst_sensitivity = sensitivity[np.arange(rw.size), worst_index]
    with np.errstate(divide="ignore"):
        worst_resolution = np.where(worst_sensitivity > 0, lsb / worst_sensitivity, np.inf)
    low_sensitivity = sensitivity[:, 0]
    fom = band_spans.min(axis=1) if figure_of_merit == "span" else -worst_resolution
    return [
        RwCandidate(
            rw=float(rw[i]),
            rank=0,
            fom=float(fom[i]),
            band_spans=tuple(float(x) for x in band_spans[i]),
            low_force_sensitivity=float(low_sensitivity[i]),
            subrange_spans=tuple(float(x) for x in sub_spans[i]),
            worst_resolution=float(worst_resolution[i]),
            worst_resolution_force=float(grid[worst_index[i]]),
        )
        for i in range(rw.size)
    ]


def explore_rw(
    *,
    series: str = "E24",
    rw_range: tuple[float, float] = (100.0, 100e3),
    force_range: tuple[float, float] = DEFAULT_FORCE_RANGE,
    split_force: float = DEFAULT_SPLIT_FORCE,
    bands: Sequence[tuple[float, float]] | None = None,
    subranges: Sequence[tuple[float, float]] = THESIS_SUBRANGES,
    figure_of_merit: FigureOfMerit = "span",
    lsb: float = 5.0 / 4096,
    law: BridgeLaw | None = None,
    circuit: Any = None,
    node: str = "out",
    reference: str | None = None,
    force_param: str = "F",
    rw_param: str = "RW",
    force_points: int = 200,
) -> RwExploration:
    """Rank the E-series values of the bridge resistance ``Rw`` of an FSR channel.

    Parameters
    ----------
    series
        ``"E12"``, ``"E24"``, ``"E96"`` ... (values in ``rw_range``).
    rw_range
        Closed interval of resistances searched, Ω.
    force_range
        ``(F_low, F_high)`` in N (thesis: up to 10 N; the FSR breaks at ~0.2 N).
    split_force
        Boundary of the default low/high force bands, N.
    bands
        Force bands of the ``"span"`` figure of merit; default
        ``[(F_low, split_force), (split_force, F_high)]``.
    subranges
        Extra bands whose spans are reported (default 4-6 N and 6-8 N).
    figure_of_merit
        ``"span"`` (maximize the smallest band span) or ``"resolution"``
        (minimize the worst force resolution for ``lsb``); see the module
        docstring.
    lsb
        ADC step in V (default 5 V / 2**12).
    law
        Bridge model; default :meth:`BridgeLaw.from_table_row` (Table 2.2.1,
        tripod (human) thumb).  Ignored when ``circuit`` is given.
    circuit, node, reference, force_param, rw_param
        Compute ``Vout(F, Rw)`` from DC operating points of a netlist instead
        (e.g. ``designs/fsr_force_channel``): ``.param force_param`` is the
        force and ``rw_param`` the element or ``.param`` holding ``Rw``.
    force_points
        Points of the logarithmic force grid of the stored curves.

    Returns
    -------
    RwExploration

    Examples
    --------
    >>> result = explore_rw(series="E12")
    >>> result.best.rw
    2200.0
    """
    series = _check_series(series)
    force_range = _check_range(force_range, "force_range", "N")
    rw_range = _check_range(rw_range, "rw_range", "ohm")
    if figure_of_merit not in _FOMS:
        raise AnalysisError(f"unknown figure of merit {figure_of_merit!r}; expected one of {_FOMS}")
    if not (math.isfinite(lsb) and lsb > 0):
        raise AnalysisError(f"lsb must be a positive voltage, got {lsb!r}")
    if bands is None:
        if not (force_range[0] < split_force < force_range[1]):
            raise AnalysisError(f"split_force {split_force:g} N must lie inside the force range "
                                f"{force_range[0]:g}-{force_range[1]:g} N")
        bands = ((force_range[0], float(split_force)), (float(split_force), force_range[1]))
    bands = tuple(_check_range(b, "each force band", "N") for b in bands)
    subranges = tuple(_check_range(b, "each sub-range", "N") for b in subranges)
    if not bands:
        raise AnalysisError("give at least one force band")
    if int(force_points) < 2:
        raise AnalysisError("force_points must be >= 2")
    model: Any = _CircuitLaw(circuit, node, force_param, rw_param, reference) if circuit is not None else (
        law if law is not None else BridgeLaw.from_table_row())
    values = np.array(series_values(series, *rw_range))
    if values.size == 0:
        raise AnalysisError(f"no {series} value in {rw_range[0]:g}-{rw_range[1]:g} ohm")
    candidates = _rw_candidates(model, values, bands, subranges, force_range, lsb, figure_of_merit)
    order = sorted(range(len(candidates)), key=lambda i: (-candidates[i].fom, candidates[i].rw))
    ranked = tuple(
        RwCandidate(**{**candidates[i].__dict__, "rank": position + 1}) for position, i in enumerate(order)
    )
    force = np.geomspace(force_range[0], force_range[1], int(force_points))
    curves = model.vout(force[None, :], values[:, None])
    if figure_of_merit == "span":
        band_text = ", ".join(f"{lo:g}-{hi:g} N" for lo, hi in bands)
        definition = (f"FOM = min over the force bands [{band_text}] of |Vout(F_high) - Vout(F_low)| "
                      "(V, larger is better): the output span of the worse band")
    else:
        definition = (f"FOM = -(LSB / min |dVout/dF| over {force_range[0]:g}-{force_range[1]:g} N) "
                      f"with LSB = {lsb:.4g} V (N, larger = finer worst-case force resolution)")
    return RwExploration(
        candidates=ranked,
        series=series,
        figure_of_merit=figure_of_merit,
        definition=definition,
        bands=bands,
        subranges=subranges,
        force_range=force_range,
        lsb=float(lsb),
        model=getattr(model, "source", ""),
        force=force,
        rw_values=values,
        curves=curves,
        _law=model,
    )


# ---------------------------------------------------------------------------
# Filter stages
# ---------------------------------------------------------------------------


def highpass_rc_cutoff(r: Any, c: Any) -> dict[str, np.ndarray]:
    """``{"fc": 1/(2π·R·C)}`` (Hz) of a first-order RC high-pass (or low-pass).

    Parameters
    ----------
    r, c
        Resistance (ohm) and capacitance (F); arrays broadcast.

    Returns
    -------
    dict
        ``{"fc": array}`` in Hz.
    """
    return {"fc": 1.0 / (2.0 * np.pi * np.asarray(r, dtype=float) * np.asarray(c, dtype=float))}


def sallen_key_highpass(r2: Any, r3: Any, c2: Any, c3: Any | None = None) -> dict[str, np.ndarray]:
    """``{"f0", "zeta"}`` of a unity-gain Sallen-Key high-pass.

    Denominator ``s² + s·(C2 + C3)/(R3·C2·C3) + 1/(R2·R3·C2·C3)`` (R2 to the
    output, R3 to ground), so ``f0 = 1/(2π·sqrt(R2·R3·C2·C3))`` and
    ``ζ = (C2 + C3)/2 · sqrt(R2/(R3·C2·C3))``, which is ``sqrt(R2/R3)`` for
    equal capacitors.

    Parameters
    ----------
    r2, r3
        Feedback resistor (to the output) and resistor to ground, ohm.
    c2, c3
        The two series capacitors, F (``c3`` defaults to ``c2``); arrays broadcast.

    Returns
    -------
    dict
        ``{"f0": Hz, "zeta": damping ratio}`` (arrays).
    """
    r2 = np.asarray(r2, dtype=float)
    r3 = np.asarray(r3, dtype=float)
    c2 = np.asarray(c2, dtype=float)
    c3 = c2 if c3 is None else np.asarray(c3, dtype=float)
    product = r2 * r3 * c2 * c3
    return {
        "f0": 1.0 / (2.0 * np.pi * np.sqrt(product)),
        "zeta": 0.5 * (c2 + c3) * np.sqrt(r2 / (r3 * c2 * c3)),
    }


@dataclass(frozen=True)
class FilterCandidate:
    """One choice of component values for a filter stage.

    Attributes
    ----------
    rank
        1 = smallest error.
    values
        Component name -> value (Ω or F).
    achieved
        Quantity (``"fc"``, ``"f0"``, ``"zeta"``) -> value.
    errors
        Quantity -> relative error ``achieved/target − 1``.
    error
        ``sqrt(Σ errors²)``, the ranking key.
    sensitivities
        Quantity -> {component -> ``∂ln q/∂ln x``}.
    worst_case
        Quantity -> (min, max) over all corners of the tolerances.
    sigma
        Quantity -> relative 1-σ spread from the sensitivities with
        uniformly distributed values (``tol/√3``).
    """

    rank: int
    values: Mapping[str, float]
    achieved: Mapping[str, float]
    errors: Mapping[str, float]
    error: float
    sensitivities: Mapping[str, Mapping[str, float]]
    worst_case: Mapping[str, tuple[float, float]]
    sigma: Mapping[str, float]

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python form (JSON-ready)."""
        return {
            "rank": self.rank,
            "values": dict(self.values),
            "achieved": dict(self.achieved),
            "errors": dict(self.errors),
            "error": self.error,
            "sensitivities": {q: dict(s) for q, s in self.sensitivities.items()},
            "worst_case": {q: list(v) for q, v in self.worst_case.items()},
            "sigma_relative": dict(self.sigma),
        }


@dataclass(frozen=True)
class FilterExploration:
    """Result of :func:`explore_highpass_rc` / :func:`explore_sallen_key`.

    Attributes
    ----------
    kind
        ``"highpass-rc"`` or ``"sallen-key-highpass"``.
    targets
        Quantity -> target value.
    series
        Resistor series and capacitor series (``{"R": "E24", "C": "E12"}``;
        ``C`` is ``"fixed"`` when the capacitor was given).
    tolerances
        Component name -> relative tolerance used for the spread.
    candidates
        The best choices, smallest error first.
    searched
        Number of value combinations evaluated.
    """

    kind: str
    targets: Mapping[str, float]
    series: Mapping[str, str]
    tolerances: Mapping[str, float]
    candidates: tuple[FilterCandidate, ...]
    searched: int

    @property
    def best(self) -> FilterCandidate:
        """The top-ranked candidate."""
        return self.candidates[0]

    def find(self, **values: float) -> FilterCandidate | None:
        """The candidate with these component values (rel. tol. 1e-6), or ``None``."""
        for item in self.candidates:
            if all(abs(item.values[k] - v) <= 1e-6 * abs(v) for k, v in values.items()):
                return item
        return None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {
            "kind": self.kind,
            "targets": dict(self.targets),
            "series": dict(self.series),
            "tolerances": dict(self.tolerances),
            "searched": self.searched,
            "candidates": [c.to_dict() for c in self.candidates],
        }

    def to_csv(self, path: str | Path | None = None) -> str:
        """One row per candidate; written atomically when ``path`` is given."""
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        names = list(self.candidates[0].values) if self.candidates else []
        quantities = list(self.targets)
        writer.writerow(["rank", *names, *quantities, *(f"error_{q}" for q in quantities), "error",
                         *(f"wc_min_{q}" for q in quantities), *(f"wc_max_{q}" for q in quantities)])
        for c in self.candidates:
            writer.writerow([c.rank, *(f"{c.values[n]:.6g}" for n in names),
                             *(f"{c.achieved[q]:.6g}" for q in quantities),
                             *(f"{c.errors[q]:.6g}" for q in quantities), f"{c.error:.6g}",
                             *(f"{c.worst_case[q][0]:.6g}" for q in quantities),
                             *(f"{c.worst_case[q][1]:.6g}" for q in quantities)])
        text = buffer.getvalue()
        if path is not None:
            from circuitlab.io.files import atomic_write_text

            atomic_write_text(path, text)
        return text

    def table(self) -> str:
        """Fixed-width text table of the candidates."""
        quantities = list(self.targets)
        names = list(self.candidates[0].values) if self.candidates else []
        units = {"fc": "Hz", "f0": "Hz", "zeta": ""}
        head = " ".join(f"{n:>8}" for n in names)
        qhead = " ".join(f"{q:>10} {'err':>7}" for q in quantities)
        whead = " ".join(f"{q + ' worst case':>23}" for q in quantities)
        lines = [f"{'rank':>4} {head} {qhead} {whead}"]
        for c in self.candidates:
            vals = " ".join(f"{format_engineering(c.values[n], digits=3):>8}" for n in names)
            qs = " ".join(f"{format_engineering(c.achieved[q], units[q], digits=4):>10} {c.errors[q] * 100:>+6.2f}%"
                          for q in quantities)
            wc = " ".join(f"{format_engineering(c.worst_case[q][0], digits=4):>10} .. "
                          f"{format_engineering(c.worst_case[q][1], units[q], digits=4):<10}" for q in quantities)
            lines.append(f"{c.rank:>4} {vals} {qs} {wc}")
        if self.candidates:
            best = self.candidates[0]
            for q in quantities:
                sens = ", ".join(f"S({n}) = {s:+.3g}" for n, s in best.sensitivities[q].items())
                lines.append(f"sensitivities of {q} (rank 1): {sens}")
        return "\n".join(lines)


def _parse_tolerances(tolerances: Mapping[str, float] | None, names: Sequence[str],
                      defaults: Mapping[str, float]) -> dict[str, float]:
    result = {name: float(defaults[name[0]]) for name in names}
    for key, value in (tolerances or {}).items():
        value = float(value)
        if not (math.isfinite(value) and 0.0 <= value < 1.0):
            raise AnalysisError(f"tolerance of {key} must be a fraction in [0, 1), got {value!r}")
        if key in result:
            result[key] = value
        elif key in ("R", "C"):
            for name in names:
                if name.startswith(key):
                    result[name] = value
        else:
            raise AnalysisError(f"unknown component {key!r} in tolerances (known: {', '.join(names)}, R, C)")
    return result


def _candidate_figures(
    function: Callable[..., dict[str, np.ndarray]],
    values: dict[str, float],
    targets: Mapping[str, float],
    tolerances: Mapping[str, float],
) -> tuple[dict[str, float], dict[str, dict[str, float]], dict[str, tuple[float, float]], dict[str, float]]:
    names = list(values)
    nominal = {q: float(v) for q, v in function(**values).items() if q in targets}
    sensitivities: dict[str, dict[str, float]] = {q: {} for q in nominal}
    step = 1e-6
    for name in names:
        up = function(**{**values, name: values[name] * (1 + step)})
        down = function(**{**values, name: values[name] * (1 - step)})
        for q in nominal:
            value = float((math.log(up[q]) - math.log(down[q])) / (math.log(1 + step) - math.log(1 - step)))
            sensitivities[q][name] = 0.0 if abs(value) < 1e-8 else round(value, 9)
    corners = list(itertools.product((-1.0, 1.0), repeat=len(names)))
    corner_values = {name: np.array([values[name] * (1 + sign[i] * tolerances[name]) for sign in corners])
                     for i, name in enumerate(names)}
    evaluated = function(**corner_values)
    worst = {q: (float(np.min(evaluated[q])), float(np.max(evaluated[q]))) for q in nominal}
    sigma = {q: float(math.sqrt(sum((sensitivities[q][n] * tolerances[n] / math.sqrt(3.0)) ** 2 for n in names)))
             for q in nominal}
    return nominal, sensitivities, worst, sigma


def _rank_filter(
    kind: str,
    function: Callable[..., dict[str, np.ndarray]],
    grids: dict[str, np.ndarray],
    targets: dict[str, float],
    tolerances: dict[str, float],
    series: dict[str, str],
    top: int,
) -> FilterExploration:
    names = list(grids)
    mesh = np.meshgrid(*grids.values(), indexing="ij", sparse=True)
    achieved = function(**dict(zip(names, mesh)))
    squared = np.zeros(np.broadcast_shapes(*(m.shape for m in mesh)))
    for q, target in targets.items():
        squared = squared + (achieved[q] / target - 1.0) ** 2
    error = np.sqrt(squared).ravel()
    # tie-break equal errors (scaled R/C sets) by the resistor farthest from 10 kΩ
    spread = np.zeros_like(squared)
    for name, m in zip(names, mesh):
        if name.startswith("R"):
            spread = np.maximum(spread, np.abs(np.log10(m / 1e4)))
    spread = spread.ravel()
    count = min(int(top), error.size)
    if count < 1:
        raise AnalysisError("top must be >= 1")
    # equal errors (to 1e-9) are ties: a resistor/capacitor set scaled by 10 and 1/10 gives the
    # same response; keep one of each, the one whose resistors are closest to 10 kΩ
    rounded = np.round(error, 9)
    order = np.lexsort((spread, rounded))
    shape = squared.shape
    chosen: list[dict[str, float]] = []
    seen: set[tuple[float, ...]] = set()
    for flat_index in order:
        index = np.unravel_index(flat_index, shape)
        key = tuple(round(float(np.broadcast_to(achieved[q], shape)[index]) / targets[q], 9) for q in targets)
        if key in seen:
            continue
        seen.add(key)
        chosen.append({name: float(grids[name][index[k]]) for k, name in enumerate(names)})
        if len(chosen) == count:
            break
    candidates = []
    for position, values in enumerate(chosen):
        nominal, sens, worst, sigma = _candidate_figures(function, values, targets, tolerances)
        errors = {q: nominal[q] / targets[q] - 1.0 for q in targets}
        candidates.append(FilterCandidate(
            rank=position + 1, values=values, achieved=nominal, errors=errors,
            error=float(math.sqrt(sum(e * e for e in errors.values()))),
            sensitivities=sens, worst_case=worst, sigma=sigma))
    return FilterExploration(kind=kind, targets=dict(targets), series=series, tolerances=dict(tolerances),
                             candidates=tuple(candidates), searched=int(error.size))


def _value_grid(series: str, value_range: tuple[float, float], what: str) -> np.ndarray:
    grid = np.array(series_values(series, *value_range))
    if grid.size == 0:
        raise AnalysisError(f"no {series} {what} in {value_range[0]:g}-{value_range[1]:g}")
    return grid


def _positive(value: float, what: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise AnalysisError(f"{what} must be a positive number, got {value!r}")
    return value


_DEFAULT_TOLERANCES = {"R": 0.01, "C": 0.05}


def _capacitor_grid(capacitor: float | None, capacitor_series: str,
                    capacitor_range: tuple[float, float]) -> tuple[np.ndarray, str]:
    """(values searched, series name): the fixed ``capacitor`` alone, or its series over the range."""
    if capacitor is not None:
        return np.array([_positive(capacitor, "capacitor")]), "fixed"
    c_series = _check_series(capacitor_series)
    return _value_grid(c_series, _check_range(capacitor_range, "capacitor_range", "F"), "capacitor"), c_series


def explore_highpass_rc(
    *,
    fc: float,
    capacitor: float | None = None,
    series: str = "E24",
    capacitor_series: str = "E6",
    resistor_range: tuple[float, float] = (100.0, 1e6),
    capacitor_range: tuple[float, float] = (1e-10, 1e-5),
    tolerances: Mapping[str, float] | None = None,
    top: int = 10,
) -> FilterExploration:
    """Choose ``R1`` (and ``C1``) of a first-order RC high-pass for a cut-off ``fc``.

    Parameters
    ----------
    fc
        Target cut-off frequency, Hz.
    capacitor
        Fixed capacitor, F; ``None`` searches ``capacitor_series`` in
        ``capacitor_range`` as well.
    series, capacitor_series
        E-series of the resistor and of the capacitor.
    resistor_range, capacitor_range
        Search intervals (Ω, F).
    tolerances
        Relative tolerances by component (``R1``, ``C1``) or kind (``R``,
        ``C``); default R 1 %, C 5 %.
    top
        Number of candidates returned.

    Examples
    --------
    >>> result = explore_highpass_rc(fc=1.06e3, capacitor=10e-9)
    >>> result.best.values["R1"], round(result.best.achieved["fc"], 1)
    (15000.0, 1061.0)
    """
    fc = _positive(fc, "fc")
    r_series = _check_series(series)
    grids = {"R1": _value_grid(r_series, _check_range(resistor_range, "resistor_range", "ohm"), "resistor")}
    grids["C1"], c_series = _capacitor_grid(capacitor, capacitor_series, capacitor_range)

    def function(R1: Any, C1: Any) -> dict[str, np.ndarray]:
        return highpass_rc_cutoff(R1, C1)

    tol = _parse_tolerances(tolerances, ["R1", "C1"], _DEFAULT_TOLERANCES)
    return _rank_filter("highpass-rc", function, grids, {"fc": fc}, tol, {"R": r_series, "C": c_series}, top)


def explore_sallen_key(
    *,
    f0: float,
    zeta: float,
    capacitor: float | None = None,
    series: str = "E24",
    capacitor_series: str = "E6",
    resistor_range: tuple[float, float] = (100.0, 1e6),
    capacitor_range: tuple[float, float] = (1e-10, 1e-5),
    tolerances: Mapping[str, float] | None = None,
    top: int = 10,
) -> FilterExploration:
    """Choose ``R2``, ``R3`` (and equal ``C``) of a unity-gain Sallen-Key high-pass.

    With equal capacitors ``C2 = C3 = C``: ``f0 = 1/(2π·C·sqrt(R2·R3))`` and
    ``ζ = sqrt(R2/R3)``.  Every (R2, R3[, C]) combination of the series is
    evaluated at once; the spread under tolerances treats C2 and C3 as
    separate parts (so ``ζ`` also depends on their mismatch).

    Parameters
    ----------
    f0, zeta
        Targets (Hz, dimensionless).
    capacitor
        Fixed value of both capacitors, F; ``None`` searches
        ``capacitor_series`` too.
    series, capacitor_series, resistor_range, capacitor_range, tolerances, top
        As in :func:`explore_highpass_rc` (components ``R2``, ``R3``, ``C2``,
        ``C3``).

    Examples
    --------
    >>> result = explore_sallen_key(f0=670.0, zeta=0.5, capacitor=10e-9)
    >>> result.best.values["R2"], result.best.values["R3"]
    (12000.0, 47000.0)
    """
    f0 = _positive(f0, "f0")
    zeta = _positive(zeta, "zeta")
    r_series = _check_series(series)
    r_grid = _value_grid(r_series, _check_range(resistor_range, "resistor_range", "ohm"), "resistor")
    grids = {"R2": r_grid, "R3": r_grid}
    grids["C"], c_series = _capacitor_grid(capacitor, capacitor_series, capacitor_range)

    def search_function(R2: Any, R3: Any, C: Any) -> dict[str, np.ndarray]:
        return sallen_key_highpass(R2, R3, C, C)

    tol = _parse_tolerances(tolerances, ["R2", "R3", "C2", "C3"], _DEFAULT_TOLERANCES)
    ranked = _rank_filter("sallen-key-highpass", search_function, grids, {"f0": f0, "zeta": zeta},
                          {"R2": tol["R2"], "R3": tol["R3"], "C": tol["C2"]},
                          {"R": r_series, "C": c_series}, top)

    def part_function(R2: Any, R3: Any, C2: Any, C3: Any) -> dict[str, np.ndarray]:
        return sallen_key_highpass(R2, R3, C2, C3)

    # recompute sensitivities and spreads with C2 and C3 as separate parts
    candidates = []
    for item in ranked.candidates:
        values = {"R2": item.values["R2"], "R3": item.values["R3"], "C2": item.values["C"],
                  "C3": item.values["C"]}
        nominal, sens, worst, sigma = _candidate_figures(part_function, values, ranked.targets, tol)
        candidates.append(FilterCandidate(rank=item.rank, values=values, achieved=nominal, errors=item.errors,
                                          error=item.error, sensitivities=sens, worst_case=worst, sigma=sigma))
    return FilterExploration(kind=ranked.kind, targets=ranked.targets, series=ranked.series, tolerances=tol,
                             candidates=tuple(candidates), searched=ranked.searched)
