"""Response metrics evaluated for a whole batch of samples at once.

A metric is a small frozen object: ``metric.evaluate(evaluator, factors)``
returns one number per sample (shape ``(n,)``) or a curve per sample
(``(n, m)``, e.g. :class:`DcTransfer`).  Evaluators come from
:mod:`circuitlab.tolerance.evaluators`.

==================  ==============================================================
metric              value per sample
==================  ==============================================================
``GainDb``          ``20 log10 |H(f)|`` at one frequency (dB)
``PhaseDeg``        phase of ``H(f)`` (degrees, in (-180, 180])
``PeakDb``          maximum of ``|H|`` over a band (grid, then golden-section refinement)
``PeakFrequency``   frequency of that maximum (Hz)
``F3db``            frequency where ``|H|`` falls ``drop_db`` below a reference
                    (default: the sample's own peak); grid bracketing, then
                    vectorized Illinois root finding on the exact response (Hz)
``F0`` / ``Zeta``   natural frequency (Hz) / damping of a pole pair, tracked per
                    sample from the nominal pair (the complex pair with the
                    smallest damping, or the one nearest ``near`` Hz)
``DcOutput``        DC value of ``V(node)``
``DcTransfer``      ``V(node)`` over a sweep of a ``.param`` (e.g. ``F`` of the FSR
                    law), shape ``(n, m)``
==================  ==============================================================
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import field, replace
from typing import Any, ClassVar

import numpy as np

from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError
from circuitlab.halfpower import HALF_POWER_DB, grid_brackets, reference_gain, refine_crossings, refine_peak

__all__ = [
    "Metric",
    "GainDb",
    "PhaseDeg",
    "PeakDb",
    "PeakFrequency",
    "F3db",
    "F0",
    "Zeta",
    "DcOutput",
    "DcTransfer",
    "AttenuationDb",
    "SlopeDb",
    "DcSlope",
    "ResponseMetric",
    "METRIC_NAMES",
    "metric_from_name",
]

DB_HALF_POWER = HALF_POWER_DB  # 3.0103 dB, the one definition (circuitlab.halfpower)


def _db(response: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore"):
        return 20 * np.log10(np.abs(response))


@dataclass(frozen=True)
class Metric:
    """Base class of metrics: an output ``V(node) - V(reference)`` of ``source``."""

    node: str
    reference: str | None = field(default=None, kw_only=True)
    source: str | None = field(default=None, kw_only=True)

    name: ClassVar[str] = "metric"
    unit: ClassVar[str] = ""
    domain: ClassVar[str] = "ac"  # "ac" or "dc"
    #: how a sensitivity ``dM / d ln x`` is normalized (:func:`~circuitlab.tolerance.worstcase.sensitivities`):
    #: ``"relative"`` -> ``d ln M / d ln x``; ``"db"`` (M = 20 log10 |q|) -> ``d ln |q| / d ln x``;
    #: ``"phase_deg"`` (an angle) -> ``d phase / d ln x`` in radians
    normalization: ClassVar[str] = "relative"

    def validation_frequencies(self) -> tuple[float, ...]:
        """Frequencies (Hz) at which a fast evaluator must agree with MNA."""
        return ()

    def prepare(self, evaluator: Any) -> "Metric":
        """A copy with nominal-dependent options filled in (default: itself)."""
        return self

    def with_circuit(self, circuit: Any, resolved: Any, *, method: str = "auto",
                     ideal_opamps: bool = False) -> "Metric":
        """A copy with what it needs besides the main evaluator (the ``circuit``, ``resolved`` tolerances, ``method``, ``ideal_opamps``): itself by default."""
        return self

    def evaluate(self, evaluator: Any, factors: np.ndarray) -> np.ndarray:
        """Metric of every sample; ``factors`` has shape ``(n, k)``."""
        raise NotImplementedError

    def label(self) -> str:
        """Human-readable description (for tables and plots)."""
        return f"{self.name} of V({self.node})"


def _positive(value: float, what: str) -> float:
    value = float(value)
    if not (value > 0 and math.isfinite(value)):
        raise AnalysisError(f"{what} must be a positive frequency in Hz (got {value!r})")
    return value


@dataclass(frozen=True)
class GainDb(Metric):
    """``20 log10 |H(frequency)|`` in dB."""

    frequency: float = 1e3
    name: ClassVar[str] = "gain_db"
    unit: ClassVar[str] = "dB"
    normalization: ClassVar[str] = "db"

    def __post_init__(self) -> None:
        object.__setattr__(self, "frequency", _positive(self.frequency, "frequency"))

    def validation_frequencies(self) -> tuple[float, ...]:
        return (self.frequency,)

    def evaluate(self, evaluator: Any, factors: np.ndarray) -> np.ndarray:
        return evaluator.bind(factors).magnitude_db(np.array([self.frequency]))[:, 0]

    def label(self) -> str:
        return f"gain of V({self.node}) at {self.frequency:g} Hz"


@dataclass(frozen=True)
class PhaseDeg(Metric):
    """Phase of ``H(frequency)`` in degrees, wrapped to (-180, 180]."""

    frequency: float = 1e3
    name: ClassVar[str] = "phase_deg"
    unit: ClassVar[str] = "deg"
    normalization: ClassVar[str] = "phase_deg"

    def __post_init__(self) -> None:
        object.__setattr__(self, "frequency", _positive(self.frequency, "frequency"))

    def validation_frequencies(self) -> tuple[float, ...]:
        return (self.frequency,)

    def evaluate(self, evaluator: Any, factors: np.ndarray) -> np.ndarray:
        return np.degrees(np.angle(evaluator.bind(factors).response(np.array([self.frequency]))[:, 0]))

    def label(self) -> str:
        return f"phase of V({self.node}) at {self.frequency:g} Hz"


def _grid(fstart: float, fstop: float, points_per_decade: int) -> np.ndarray:
    from circuitlab.analysis.ac import frequency_grid

    return frequency_grid(fstart, fstop, points_per_decade)


def _refine_peak(bound: Any, grid: np.ndarray, magnitude_db: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample peak (dB) and its frequency: :func:`circuitlab.halfpower.refine_peak` on the batch."""
    index = np.argmax(magnitude_db, axis=1)
    interior = (index > 0) & (index < magnitude_db.shape[1] - 1)
    sub = _Subset(bound, interior)
    return refine_peak(lambda f: _db(sub.response_at(f)), grid, magnitude_db)


class _Subset:
    """Per-sample frequency evaluation restricted to the samples in ``mask``."""

    def __init__(self, bound: Any, mask: np.ndarray) -> None:
        self.bound = bound
        self.mask = mask
        self.all = bool(mask.all())

    def response_at(self, frequency: np.ndarray) -> np.ndarray:
        """``frequency`` has one entry per selected sample."""
        if self.all:
            return self.bound.response_at(frequency[:, None])[:, 0]
        # the batch is bound as a whole: unselected samples are evaluated at a harmless frequency
        full = np.full(self.mask.size, float(np.median(frequency)) if frequency.size else 1.0)
        full[self.mask] = frequency
        return self.bound.response_at(full[:, None])[:, 0][self.mask]


@dataclass(frozen=True)
class PeakDb(Metric):
    """Maximum of ``|H|`` in dB over ``fstart .. fstop`` (refined between grid points)."""

    fstart: float = 1.0
    fstop: float = 1e6
    points_per_decade: int = 20
    name: ClassVar[str] = "peak_db"
    unit: ClassVar[str] = "dB"
    normalization: ClassVar[str] = "db"

    def validation_frequencies(self) -> tuple[float, ...]:
        return tuple(_grid(self.fstart, self.fstop, max(2, self.points_per_decade // 4)))

    def _peak(self, evaluator: Any, factors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        bound = evaluator.bind(factors)
        grid = _grid(self.fstart, self.fstop, self.points_per_decade)
        return _refine_peak(bound, grid, _db(bound.response(grid)))

    def evaluate(self, evaluator: Any, factors: np.ndarray) -> np.ndarray:
        return self._peak(evaluator, factors)[0]

    def label(self) -> str:
        return f"peak gain of V({self.node}) in {self.fstart:g}-{self.fstop:g} Hz"


@dataclass(frozen=True)
class PeakFrequency(PeakDb):
    """Frequency (Hz) of the maximum of ``|H|`` over ``fstart .. fstop``."""

    name: ClassVar[str] = "f_peak"
    unit: ClassVar[str] = "Hz"
    normalization: ClassVar[str] = "relative"

    def evaluate(self, evaluator: Any, factors: np.ndarray) -> np.ndarray:
        return self._peak(evaluator, factors)[1]

    def label(self) -> str:
        return f"frequency of the peak of V({self.node})"


@dataclass(frozen=True)
class F3db(Metric):
    """Frequency (Hz) where ``|H|`` is ``drop_db`` below the reference level.

    Parameters
    ----------
    fstart, fstop, points_per_decade
        Search grid.
    reference_db
        Reference level in dB; ``None`` (default): the sample's DC gain when it
        passes DC, else its pass-band gain (``level_reference``), as
        :mod:`circuitlab.halfpower` defines the −3 dB corner.
    drop_db
        Distance below the reference (3.0103 dB: half power).
    edge
        ``"first"`` (lowest-frequency crossing, the corner of a high-pass)
        or ``"last"`` (highest, the corner of a low-pass).  Samples without a
        crossing give NaN.
    passband_hz
        Band of interest ``(low, high)`` in Hz whose peak is the pass-band gain
        (``level_reference="peak"``); default the whole search grid.
    level_reference
        The pass-band gain of a sample that does not pass DC:
        ``"peak"`` (default) — its own peak over the grid (refined);
        ``"ideal_peak"`` — the peak of the *same sample with ideal op-amps*
        (its nominal pass-band gain, as a datasheet quotes it, and as a
        design.toml ``measure = { kind = "corner", reference = "ideal_peak" }``
        defines the corner).  The ideal-op-amp evaluator is attached by
        :meth:`with_circuit`.
    """

    fstart: float = 1.0
    fstop: float = 1e6
    points_per_decade: int = 20
    reference_db: float | None = None
    drop_db: float = DB_HALF_POWER
    edge: str = "first"
    level_reference: str = "peak"
    passband_hz: tuple[float, float] | None = None
    ideal_evaluator: Any = field(default=None, repr=False, compare=False)
    nominal_reference: tuple[float, bool] | None = field(default=None, repr=False, compare=False)
    name: ClassVar[str] = "f3db"
    unit: ClassVar[str] = "Hz"

    def __post_init__(self) -> None:
        if self.edge not in ("first", "last"):
            raise AnalysisError(f"edge must be 'first' or 'last' (got {self.edge!r})")
        if self.level_reference not in ("peak", "ideal_peak"):
            raise AnalysisError(f"level_reference must be 'peak' or 'ideal_peak' (got {self.level_reference!r})")
        drop = float(self.drop_db)
        if not math.isfinite(drop) or (self.reference_db is None and drop <= 0):
            # below the peak by <= 0 dB there is no crossing: every sample would be NaN
            raise AnalysisError(f"drop_db must be a positive number of dB below the peak (got {self.drop_db!r})")

    def validation_frequencies(self) -> tuple[float, ...]:
        return tuple(_grid(self.fstart, self.fstop, max(2, self.points_per_decade // 4)))

    def with_circuit(self, circuit: Any, resolved: Any, *, method: str = "auto",
                     ideal_opamps: bool = False) -> "F3db":
        if self.reference_db is not None or self.level_reference != "ideal_peak" or self.ideal_evaluator is not None:
            return self
        from circuitlab.tolerance.evaluators import build_evaluator

        ideal = build_evaluator(circuit, resolved, node=self.node, reference=self.reference, source=self.source,
                                method=method, frequencies=self.validation_frequencies(), ideal_opamps=True)
        return replace(self, ideal_evaluator=ideal)

    def prepare(self, evaluator: Any) -> "F3db":
        # the nominal circuit's reference level, so the result's label reports it
        if self.reference_db is not None:
            return self
        count = len(evaluator.paths) if hasattr(evaluator, "paths") else evaluator.resolved.size
        factors = np.ones((1, count))
        level, use_dc = self.reference_levels(evaluator, factors, _grid(self.fstart, self.fstop,
                                                                        self.points_per_decade))
        return replace(self, nominal_reference=(float(level[0]), bool(use_dc[0])))

    def reference_levels(self, evaluator: Any, factors: np.ndarray,
                         grid: np.ndarray, magnitude_db: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Reference gain (dB) of each sample and whether it is its DC gain (:mod:`circuitlab.halfpower`)."""
        bound = evaluator.bind(factors)
        if self.reference_db is not None:
            return np.full(factors.shape[0], float(self.reference_db)), np.zeros(factors.shape[0], dtype=bool)
        if magnitude_db is None:
            magnitude_db = _db(bound.response(grid))
        if self.level_reference == "ideal_peak":
            if self.ideal_evaluator is None:
                raise AnalysisError("F3db(level_reference='ideal_peak') needs its ideal-op-amp evaluator: "
                                    "call with_circuit(circuit, resolved) first (monte_carlo does)")
            ideal = self.ideal_evaluator.bind(factors)
            passband = _refine_peak(ideal, grid, _db(ideal.response(grid)))[0]
        elif self.passband_hz is None:
            passband = _refine_peak(bound, grid, magnitude_db)[0]
        else:  # the peak over the band of interest
            inside = (grid >= self.passband_hz[0]) & (grid <= self.passband_hz[1])
            if not inside.any():
                raise AnalysisError(f"no frequency of the {self.fstart:g}-{self.fstop:g} Hz grid lies in the "
                                    f"pass band {self.passband_hz[0]:g}-{self.passband_hz[1]:g} Hz")
            passband = _refine_peak(bound, grid[inside], magnitude_db[:, inside])[0]
        try:
            with np.errstate(divide="ignore", invalid="ignore"):
                dc = _db(bound.response(np.zeros(1)))[:, 0]
        except AnalysisError:  # no DC solution (a node held only by capacitors): it does not pass DC
            dc = np.full(factors.shape[0], -np.inf)
        return reference_gain(dc, passband)

    def evaluate(self, evaluator: Any, factors: np.ndarray) -> np.ndarray:
        bound = evaluator.bind(factors)
        grid = _grid(self.fstart, self.fstop, self.points_per_decade)
        magnitude = _db(bound.response(grid))
        reference, _use_dc = self.reference_levels(evaluator, factors, grid, magnitude)
        level = reference - self.drop_db
        return crossing_frequency(bound, grid, magnitude, level, edge=self.edge)

    def _reference_text(self) -> str:
        if self.reference_db is not None:
            return f"{self.reference_db:g} dB"
        low, high = self.passband_hz or (self.fstart, self.fstop)
        passband = ("the pass-band peak with ideal op-amps" if self.level_reference == "ideal_peak"
                    else f"the peak over {low:g}-{high:g} Hz")
        text = f"the DC gain when the sample passes DC, else {passband}"
        if self.nominal_reference is not None:
            level, use_dc = self.nominal_reference
            text += f"; nominal: {'the DC gain' if use_dc else passband.removeprefix('the ')} {level:.3f} dB"
        return text

    def label(self) -> str:
        return (f"-{self.drop_db:.3g} dB frequency of V({self.node}) ({self.edge} crossing, "
                f"below {self._reference_text()})")

    def definition(self) -> str:
        """One line: which level the crossing is measured at."""
        edge = "lowest" if self.edge == "first" else "highest"
        return f"{edge} frequency where |H| is {self.drop_db:.4g} dB below {self._reference_text()}"


def crossing_frequency(bound: Any, grid: np.ndarray, magnitude_db: np.ndarray, level_db: np.ndarray,
                       *, edge: str = "first") -> np.ndarray:
    """Per-sample frequency where the magnitude crosses ``level_db``: the ``edge`` bracket of the
    grid, refined on the exact response (:func:`circuitlab.halfpower.refine_crossings`)."""
    n, m = magnitude_db.shape
    rows, index = grid_brackets(magnitude_db, level_db)
    result = np.full(n, np.nan)
    if rows.size == 0:
        return result
    # rows are sorted, so a sample's brackets are contiguous: keep its first or its last
    keep = np.r_[True, rows[1:] != rows[:-1]] if edge == "first" else np.r_[rows[1:] != rows[:-1], True]
    rows, index = rows[keep], index[keep]
    has = np.zeros(n, dtype=bool)
    has[rows] = True
    sub = _Subset(bound, has)
    result[rows] = refine_crossings(lambda f: _db(sub.response_at(f)), grid[index], grid[index + 1],
                                    np.asarray(level_db, dtype=float)[rows], low_db=magnitude_db[rows, index],
                                    high_db=magnitude_db[rows, index + 1])
    return result


@dataclass(frozen=True)
class _PolePair(Metric):
    near: float | None = None
    nominal_omega: float | None = None
    name: ClassVar[str] = "pole_pair"

    def prepare(self, evaluator: Any) -> "_PolePair":
        poles = evaluator.nominal().poles()[0]
        poles = poles[np.isfinite(poles)]
        if poles.size < 2:
            raise AnalysisError(f"{self.name} needs a pole pair, but the nominal V({self.node}) has "
                                f"{poles.size} finite pole{'' if poles.size == 1 else 's'}")
        if self.near is not None:
            target = 2 * math.pi * _positive(self.near, "near")
            choice = poles[np.argmin(np.abs(np.log(np.abs(poles) / target)))]
        else:
            complex_poles = poles[np.abs(poles.imag) > 1e-9 * np.abs(poles)]
            if complex_poles.size == 0:
                raise AnalysisError("the nominal circuit has no complex pole pair; "
                                    "give near= (Hz) to pick a pair of real poles")
            damping = -complex_poles.real / np.abs(complex_poles)
            choice = complex_poles[np.argmin(damping)]
        return replace(self, nominal_omega=float(abs(choice)))

    def _pairs(self, evaluator: Any, factors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        prepared = self if self.nominal_omega is not None else self.prepare(evaluator)
        poles = evaluator.bind(factors).poles()
        distance = np.abs(np.log(np.abs(poles) / prepared.nominal_omega))
        distance = np.where(np.isfinite(distance), distance, np.inf)
        order = np.argsort(distance, axis=1)[:, :2]
        pair = np.take_along_axis(poles, order, axis=1)
        first, second = pair[:, 0], pair[:, 1]
        conjugate = np.abs(first.imag) > 1e-9 * np.abs(first)
        omega = np.where(conjugate, np.abs(first), np.sqrt(np.abs(first.real * second.real)))
        zeta = np.where(conjugate, -first.real / np.abs(first),
                        -(first.real + second.real) / (2 * np.where(omega > 0, omega, 1.0)))
        return omega, zeta


@dataclass(frozen=True)
class F0(_PolePair):
    """Natural frequency (Hz) of a pole pair (second-order section)."""

    name: ClassVar[str] = "f0"
    unit: ClassVar[str] = "Hz"

    def evaluate(self, evaluator: Any, factors: np.ndarray) -> np.ndarray:
        return self._pairs(evaluator, factors)[0] / (2 * math.pi)

    def label(self) -> str:
        return "natural frequency of the pole pair"


@dataclass(frozen=True)
class Zeta(_PolePair):
    """Damping ratio of a pole pair (second-order section)."""

    name: ClassVar[str] = "zeta"
    unit: ClassVar[str] = ""

    def evaluate(self, evaluator: Any, factors: np.ndarray) -> np.ndarray:
        return self._pairs(evaluator, factors)[1]

    def label(self) -> str:
        return "damping ratio of the pole pair"


@dataclass(frozen=True)
class DcOutput(Metric):
    """DC value of ``V(node)`` (V), optionally with ``.param`` settings ``values`` (``(("F", 0.2),)``)."""

    values: tuple[tuple[str, float], ...] = ()
    name: ClassVar[str] = "dc_v"
    unit: ClassVar[str] = "V"
    domain: ClassVar[str] = "dc"

    def evaluate(self, evaluator: Any, factors: np.ndarray) -> np.ndarray:
        if not self.values:
            return np.real(evaluator.bind(factors).dc_output())
        n = np.asarray(factors).shape[0]
        extra = {name: np.full(n, float(value)) for name, value in self.values}
        return np.real(evaluator.bind(factors, extra).dc_output())

    def label(self) -> str:
        return f"DC V({self.node})"


@dataclass(frozen=True)
class DcTransfer(Metric):
    """``V(node)`` at DC over a sweep of a ``.param`` (e.g. the force ``F``): shape ``(n, m)``."""

    parameter: str = "F"
    values: tuple[float, ...] = ()
    name: ClassVar[str] = "dc_transfer"
    unit: ClassVar[str] = "V"
    domain: ClassVar[str] = "dc"

    def __post_init__(self) -> None:
        values = tuple(float(v) for v in np.atleast_1d(np.asarray(self.values, dtype=float)))
        if not values:
            raise AnalysisError("DcTransfer needs the sweep values")
        object.__setattr__(self, "values", values)

    def evaluate(self, evaluator: Any, factors: np.ndarray) -> np.ndarray:
        factors = np.asarray(factors, dtype=float)
        n = factors.shape[0]
        m = len(self.values)
        sweep = np.asarray(self.values)[None, :]
        expanded = np.repeat(factors, m, axis=0)
        bound = evaluator.bind(expanded, {self.parameter: np.tile(sweep[0], n)})
        return np.real(bound.dc_output()).reshape(n, m)

    def label(self) -> str:
        return f"DC V({self.node}) over {self.parameter}"


@dataclass(frozen=True)
class AttenuationDb(Metric):
    """Pass-band peak minus the gain at ``frequency`` (dB): a design's ``attenuation_db`` measure.

    The peak is the largest ``20 log10 |H|`` on a 100-points-per-decade grid
    over ``band`` (the design's ``band_hz``, else 1 Hz .. ``frequency``), as
    :func:`circuitlab.design.spec.measure` takes it.
    """

    frequency: float = 1e3
    band: tuple[float, float] = (1.0, 1e3)
    name: ClassVar[str] = "attenuation_db"
    unit: ClassVar[str] = "dB"
    normalization: ClassVar[str] = "db"

    def __post_init__(self) -> None:
        object.__setattr__(self, "frequency", _positive(self.frequency, "frequency"))
        low, high = (float(x) for x in self.band)
        # like the design's measurement: a band starting at 0 Hz (DC) is searched from 1 mHz
        object.__setattr__(self, "band", (max(low, 1e-3), _positive(high, "band stop")))

    def _grid(self) -> np.ndarray:
        return _grid(self.band[0], self.band[1], 100)

    def validation_frequencies(self) -> tuple[float, ...]:
        return (self.frequency, *self._grid()[:: 50])

    def evaluate(self, evaluator: Any, factors: np.ndarray) -> np.ndarray:
        grid = self._grid()
        magnitude = evaluator.bind(factors).magnitude_db(np.concatenate([grid, [self.frequency]]))
        return np.max(magnitude[:, :-1], axis=1) - magnitude[:, -1]

    def label(self) -> str:
        return f"attenuation of V({self.node}) at {self.frequency:g} Hz below its pass-band peak"


@dataclass(frozen=True)
class SlopeDb(Metric):
    """``(gain_db(to_hz) - gain_db(from_hz)) / log10(to_hz / from_hz)`` in dB/decade."""

    from_hz: float = 10.0
    to_hz: float = 100.0
    name: ClassVar[str] = "slope_db"
    unit: ClassVar[str] = "dB/decade"
    normalization: ClassVar[str] = "relative"

    def __post_init__(self) -> None:
        object.__setattr__(self, "from_hz", _positive(self.from_hz, "from_hz"))
        object.__setattr__(self, "to_hz", _positive(self.to_hz, "to_hz"))

    def validation_frequencies(self) -> tuple[float, ...]:
        return (self.from_hz, self.to_hz)

    def evaluate(self, evaluator: Any, factors: np.ndarray) -> np.ndarray:
        magnitude = evaluator.bind(factors).magnitude_db(np.array([self.from_hz, self.to_hz]))
        return (magnitude[:, 1] - magnitude[:, 0]) / math.log10(self.to_hz / self.from_hz)

    def label(self) -> str:
        return f"slope of |V({self.node})| from {self.from_hz:g} to {self.to_hz:g} Hz"


@dataclass(frozen=True)
class DcSlope(Metric):
    """``(V(node) at parameter = high - at low) / (high - low)``, other ``.param`` settings ``values``."""

    parameter: str = "F"
    low: float = 0.0
    high: float = 1.0
    values: tuple[tuple[str, float], ...] = ()
    name: ClassVar[str] = "dc_slope"
    unit: ClassVar[str] = "V/unit"
    domain: ClassVar[str] = "dc"

    def evaluate(self, evaluator: Any, factors: np.ndarray) -> np.ndarray:
        factors = np.asarray(factors, dtype=float)
        n = factors.shape[0]
        extra = {name: np.full(2 * n, float(value)) for name, value in self.values}
        extra[self.parameter] = np.tile([float(self.low), float(self.high)], n)
        output = np.real(evaluator.bind(np.repeat(factors, 2, axis=0), extra).dc_output()).reshape(n, 2)
        return (output[:, 1] - output[:, 0]) / (float(self.high) - float(self.low))

    def label(self) -> str:
        return f"DC slope of V({self.node}) over {self.parameter} = {self.low:g} .. {self.high:g}"


@dataclass(frozen=True)
class ResponseMetric(Metric):
    """A custom metric ``function(response) -> (n,)`` of the responses at ``frequencies`` (shape (n, m))."""

    frequencies: tuple[float, ...] = (1e3,)
    function: Callable[[np.ndarray], np.ndarray] | None = None
    title: str = "custom"
    name: ClassVar[str] = "custom"

    def validation_frequencies(self) -> tuple[float, ...]:
        return tuple(self.frequencies)

    def evaluate(self, evaluator: Any, factors: np.ndarray) -> np.ndarray:
        if self.function is None:
            raise AnalysisError("ResponseMetric needs function=")
        response = evaluator.bind(factors).response(np.asarray(self.frequencies, dtype=float))
        return np.asarray(self.function(response), dtype=float)

    def label(self) -> str:
        return self.title


#: metric names accepted by the CLI ``--metric``
METRIC_NAMES = ("gain_db", "phase_deg", "peak_db", "f_peak", "f3db", "f0", "zeta", "dc_v", "attenuation_db")


def metric_from_name(name: str, *, node: str, frequency: float | None = None,
                     reference: str | None = None, source: str | None = None,
                     **options: Any) -> Metric:
    """A metric from its CLI name (see :data:`METRIC_NAMES`).

    Parameters
    ----------
    name
        ``gain_db``, ``phase_deg``, ``peak_db``, ``f_peak``, ``f3db``, ``f0``,
        ``zeta``, ``dc_v`` or ``attenuation_db`` (case-insensitive).
    node
        Output node.
    frequency
        Hz: the frequency of ``gain_db``/``phase_deg``/``attenuation_db`` (required there), the
        pole-pair hint of ``f0``/``zeta``; unused otherwise.
    reference
        Reference node of the output (default ground).
    source
        Excite only this source (default the netlist's AC sources).
    **options
        Fields of the search-grid metrics (``peak_db``, ``f_peak``, ``f3db``):
        ``fstart``, ``fstop``, ``points_per_decade`` and, for ``f3db``,
        ``edge``, ``reference_db``, ``drop_db``, ``level_reference``.

    Returns
    -------
    Metric
    """
    common = {"reference": reference, "source": source}
    key = name.strip().lower()
    if key in ("gain_db", "gain"):
        if frequency is None:
            raise AnalysisError("gain_db needs a frequency (--freq)")
        return GainDb(node, frequency=frequency, **common)
    if key in ("phase_deg", "phase"):
        if frequency is None:
            raise AnalysisError("phase_deg needs a frequency (--freq)")
        return PhaseDeg(node, frequency=frequency, **common)
    if key == "peak_db":
        return PeakDb(node, **options, **common)
    if key == "f_peak":
        return PeakFrequency(node, **options, **common)
    if key == "f3db":
        return F3db(node, **options, **common)
    if key == "f0":
        return F0(node, near=frequency, **common)
    if key == "zeta":
        return Zeta(node, near=frequency, **common)
    if key == "dc_v":
        return DcOutput(node, **common)
    if key == "attenuation_db":
        if frequency is None:
            raise AnalysisError("attenuation_db needs a frequency (--freq)")
        # pass band 1 Hz .. frequency unless a design's spec supplies its band_hz
        return AttenuationDb(node, frequency=frequency, band=(1.0, frequency), **common)
    raise AnalysisError(f"unknown metric {name!r} (use one of: {', '.join(METRIC_NAMES)})")
