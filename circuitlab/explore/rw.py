"""Wheatstone-bridge resistance ``Rw`` of the FSR force channel (§2.3.3, Fig. 2.10).

The figures of merit are described in :mod:`circuitlab.explore`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from circuitlab.analysis.results_export import dataframe, exact_csv_text, json_safe, write_csv
from circuitlab.data_classes import dataclass
from circuitlab.explore._common import _check_range, _check_series
from circuitlab.errors import AnalysisError
from circuitlab.values import format_engineering, series_values

__all__ = [
    "DEFAULT_FORCE_RANGE",
    "DEFAULT_SPLIT_FORCE",
    "THESIS_SUBRANGES",
    "BridgeLaw",
    "RwCandidate",
    "RwExploration",
    "explore_rw",
]

#: Force range of the thesis' Rw discussion ("up to 10 N"), N.
DEFAULT_FORCE_RANGE = (0.2, 10.0)
#: Force separating the low- and high-force bands of the default figure of merit, N.
DEFAULT_SPLIT_FORCE = 3.0
#: The thesis' example high-force sub-ranges (§2.3.3), N.
THESIS_SUBRANGES = ((4.0, 6.0), (6.0, 8.0))

FigureOfMerit = Literal["span", "resolution"]
_FOMS = ("span", "resolution")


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
    table_row
        ``"OBJECT/SENSOR"`` when the law is a row of thesis Table 2.2.1
        (:meth:`from_table_row`), else ``None``; only then are the thesis'
        example resistances (1 kΩ, 2.2 kΩ, 30 kΩ, §2.3.3) shown beside a ranking.
    """

    a: float
    b: float
    supply: float
    gain: float = 2.0
    output_offset: float = 0.0
    topology: str = "fsr_top"
    source: str = ""
    table_row: str | None = None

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
            table_row=f"{object_name}/{sensor}",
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
    vout_range
        Lowest and highest ``Vout`` over the force range, V.
    adc_excess
        How far ``Vout`` leaves the ADC input range, V (0 inside it, or
        without an ADC range).
    """

    rw: float
    rank: int
    fom: float
    band_spans: tuple[float, ...]
    low_force_sensitivity: float
    subrange_spans: tuple[float, ...]
    worst_resolution: float
    worst_resolution_force: float
    vout_range: tuple[float, float] = (math.nan, math.nan)
    adc_excess: float = 0.0

    @property
    def within_adc(self) -> bool:
        """Whether ``Vout`` stays inside the ADC input range over the whole force range."""
        return self.adc_excess <= 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form (non-finite numbers as None)."""
        return json_safe({
            "rw_ohm": self.rw,
            "rank": self.rank,
            "fom": self.fom,
            "band_spans_v": list(self.band_spans),
            "low_force_sensitivity_v_per_n": self.low_force_sensitivity,
            "subrange_spans_v": list(self.subrange_spans),
            "worst_resolution_n": self.worst_resolution,
            "worst_resolution_force_n": self.worst_resolution_force,
            "vout_range_v": list(self.vout_range),
            "adc_excess_v": self.adc_excess,
            "within_adc": self.within_adc,
        })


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
    adc_range
        ADC input range ``(low, high)`` the output must stay in, V (``None``: not checked).
        Candidates that leave it are ranked after every candidate that does not.
    reference_values
        Resistances shown beside the ranking: the thesis' 1 kΩ, 2.2 kΩ and
        30 kΩ (§2.3.3) for a law from thesis Table 2.2.1, else none.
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
    adc_range: tuple[float, float] | None = None
    reference_values: tuple[float, ...] = ()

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
                              self.force_range, self.lsb, self.figure_of_merit, self.adc_range)[0]

    def vout(self, force: Any, rw: Any) -> np.ndarray:
        """``Vout`` of the model used, for any forces and resistances."""
        return self._law.vout(force, rw)

    def to_dict(self, *, top: int | None = None) -> dict[str, Any]:
        """JSON-safe summary (``top`` candidates, default all; non-finite numbers as None)."""
        chosen = self.candidates if top is None else self.candidates[:top]
        return json_safe({
            "series": self.series,
            "figure_of_merit": self.figure_of_merit,
            "definition": self.definition,
            "bands_n": [list(b) for b in self.bands],
            "subranges_n": [list(b) for b in self.subranges],
            "force_range_n": list(self.force_range),
            "lsb_v": self.lsb,
            "model": self.model,
            "adc_range_v": None if self.adc_range is None else list(self.adc_range),
            "outside_adc": sum(not c.within_adc for c in self.candidates),
            "reference_values_ohm": list(self.reference_values),
            "candidates": [c.to_dict() for c in chosen],
        })

    def _columns(self) -> dict[str, Any]:
        items = self.candidates
        columns: dict[str, Any] = {"rank": [c.rank for c in items], "rw_ohm": [c.rw for c in items],
                                   "fom": [c.fom for c in items]}
        columns.update({f"span_{lo:g}_{hi:g}N_v": [c.band_spans[j] for c in items]
                        for j, (lo, hi) in enumerate(self.bands)})
        columns["sens_low_v_per_n"] = [c.low_force_sensitivity for c in items]
        columns.update({f"span_{lo:g}_{hi:g}N_v": [c.subrange_spans[j] for c in items]
                        for j, (lo, hi) in enumerate(self.subranges)})
        columns.update({"worst_resolution_n": [c.worst_resolution for c in items],
                        "worst_resolution_force_n": [c.worst_resolution_force for c in items]})
        return columns

    def to_csv(self, path: str | Path | None = None, *, inputs: Sequence[str | Path] = ()) -> str:
        """One row per candidate, best first (numbers exact); atomic when ``path`` is given, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def plot(self, ax: Any = None, *, rw: Sequence[float] | None = None, highlight: Sequence[float] = ()) -> Any:
        """``Vout(F)`` for several ``Rw`` (like thesis Fig. 2.10): :func:`circuitlab.figures.rw_family_figure`'s Figure.

        ``rw`` selects the curves (default :meth:`plot_values`); ``highlight`` are drawn thicker.
        """
        from circuitlab.figures import rw_family_figure

        chosen = list(rw) if rw is not None else list(self.plot_values())
        return rw_family_figure(self, rw=chosen, highlight=tuple(highlight) or (self.best.rw,), ax=ax)

    def plot_values(self) -> tuple[float, ...]:
        """Resistances drawn by default: the best, the series values nearest a third and three
        times it (the trade-off on either side), and :attr:`reference_values`."""
        best = self.best.rw
        values = {best, *self.reference_values}
        for factor in (1 / 3, 3.0):
            nearest = self.rw_values[np.argmin(np.abs(np.log(self.rw_values / (best * factor))))]
            values.add(float(nearest))
        return tuple(sorted(values))

    def fom_text(self, candidate: Any) -> str:
        """A candidate's figure of merit as the table shows it: the span in V, or the resolution in mN."""
        if self.figure_of_merit == "span":
            return f"{candidate.fom:.4g} V"
        # RwCandidate.fom of ``resolution`` is the negated force step per LSB, so that a larger FOM
        # is better for both figures of merit
        return f"{-candidate.fom * 1e3:.3g} mN"

    def table(self, count: int = 10) -> str:
        """Fixed-width text table of the ``count`` best candidates."""
        bands = " ".join(f"{f'dV {lo:g}-{hi:g}N':>11}" for lo, hi in self.bands)
        subs = " ".join(f"{f'dV {lo:g}-{hi:g}N':>11}" for lo, hi in self.subranges)
        lines = [f"{'rank':>4} {'Rw':>9} {'FOM':>10} {bands} {'S(Flow)':>9} {subs} {'dF worst':>9} "
                 f"{'Vout range':>17}"]
        for c in self.top(count):
            fom = self.fom_text(c)
            spans = " ".join(f"{x:>9.3f} V" for x in c.band_spans)
            sub = " ".join(f"{x:>9.3f} V" for x in c.subrange_spans)
            flag = "" if c.within_adc else f"  OUTSIDE ADC by {c.adc_excess:.3g} V"
            lines.append(f"{c.rank:>4} {format_engineering(c.rw, 'Ω', digits=3):>9} {fom:>10} {spans} "
                         f"{c.low_force_sensitivity:>5.3f} V/N {sub} {c.worst_resolution * 1e3:>6.3g} mN "
                         f"{c.vout_range[0]:>7.3f}..{c.vout_range[1]:<7.3f}V{flag}")
        return "\n".join(lines)


def _rw_candidates(
    law: Any,
    rw: np.ndarray,
    bands: Sequence[tuple[float, float]],
    subranges: Sequence[tuple[float, float]],
    force_range: tuple[float, float],
    lsb: float,
    figure_of_merit: str,
    adc_range: tuple[float, float] | None = None,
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
    volts = law.vout(grid[None, :], rw_column)
    low_volts, high_volts = volts.min(axis=1), volts.max(axis=1)
    if adc_range is None:
        excess = np.zeros(rw.size)
    else:
        excess = np.maximum(np.maximum(adc_range[0] - low_volts, high_volts - adc_range[1]), 0.0)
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
            vout_range=(float(low_volts[i]), float(high_volts[i])),
            adc_excess=float(excess[i]),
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
    adc_range: tuple[float, float] | None = None,
    reference_values: Sequence[float] | None = None,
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
    adc_range
        ADC input range ``(low, high)`` in V: a candidate whose ``Vout`` leaves
        it anywhere in the force range is flagged (:attr:`RwCandidate.adc_excess`)
        and ranked after all candidates that stay inside, whatever its figure of merit.
    reference_values
        Resistances to show beside the ranking; default the thesis' 1 kΩ,
        2.2 kΩ and 30 kΩ when the law is a Table 2.2.1 row, else none.

    Notes
    -----
    The thesis' ranking (2.2 kΩ as the balanced choice) is a property of its
    calibration row "tripod (human), thumb": with the span figure of merit over
    E24, 2.2 kΩ ranks 2nd for that row and for "tripod (robotic), thumb", but
    12th to 41st for the other six rows of Table 2.2.1 (each row's own a, b and
    implied supply); each sensor needs its own search.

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
    if adc_range is not None:
        adc_range = (float(adc_range[0]), float(adc_range[1]))
        if not (math.isfinite(adc_range[0]) and math.isfinite(adc_range[1]) and adc_range[0] < adc_range[1]):
            raise AnalysisError(f"adc_range must be (low, high) volts with low < high, got {adc_range!r}")
    candidates = _rw_candidates(model, values, bands, subranges, force_range, lsb, figure_of_merit, adc_range)
    order = sorted(range(len(candidates)),
                   key=lambda i: (not candidates[i].within_adc, -candidates[i].fom, candidates[i].rw))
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
                      f"with LSB = {lsb:.4g} V (N, larger = finer worst-case force resolution; shown as the "
                      f"worst force step LSB / min |dVout/dF|, in mN, smaller is better)")
    if adc_range is not None:
        definition += (f"; candidates whose Vout leaves the ADC input range {adc_range[0]:g}..{adc_range[1]:g} V "
                       "anywhere in the force range are ranked last (flagged)")
    if reference_values is None:
        from_table = circuit is None and (law is None or getattr(law, "table_row", None) is not None)
        reference_values = (1e3, 2.2e3, 30e3) if from_table else ()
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
        adc_range=adc_range,
        reference_values=tuple(float(v) for v in reference_values),
    )
