"""E-series value search for the slip stage's filter sections.

RC high-pass and unity-gain equal-C Sallen-Key high-pass; see
:mod:`circuitlab.explore` for the ranking and the tolerance spread.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from circuitlab.explore._common import _check_range, _check_series
from circuitlab.explore.results_filters import FilterCandidate, FilterExploration
from circuitlab.errors import AnalysisError
from circuitlab.values import series_values

__all__ = [
    "FilterCandidate",
    "FilterExploration",
    "explore_highpass_rc",
    "explore_sallen_key",
    "highpass_rc_cutoff",
    "sallen_key_highpass",
]

#: ranking cost of one value outside E12 (resistors) or E6 (capacitors), as relative error: an uncommon
#: value must bring the response 0.5 % closer to the target to rank above a common one
UNCOMMON_PENALTY = 0.005
_COMMON = {"R": "E12", "C": "E6"}


def _uncommon(name: str, values: np.ndarray) -> np.ndarray:
    """1 where a value is outside the common series of its part letter (E12 for R, E6 for C), else 0."""
    from circuitlab.values import E_SERIES

    mantissas = np.array(E_SERIES[_COMMON[name[0]]])
    values = np.asarray(values, dtype=float)
    # + 1e-9: a value a rounding error below a power of ten reads as mantissa 1 of that decade, not 9.99...
    mantissa = values / 10.0 ** np.floor(np.log10(values) + 1e-9)
    return (~np.any(np.abs(mantissa[..., None] / mantissas - 1) < 1e-6, axis=-1)).astype(float)


# ---------------------------------------------------------------------------
# Filter stages
# ---------------------------------------------------------------------------


def highpass_rc_cutoff(r: Any, c: Any) -> dict[str, np.ndarray]:
    """``{"fc": 1/(2π·R·C)}`` (Hz) of a first-order RC high-pass (or low-pass).

    Parameters
    ----------
    r, c
        Resistance (ohm) and capacitance (F); arrays broadcast.

    Examples
    --------
    The slip stage's input high-pass, R1 = 15 kΩ and C1 = 10 nF (thesis §4.4.2):

    >>> round(float(highpass_rc_cutoff(15e3, 10e-9)["fc"]), 1)
    1061.0
    """
    return {"fc": 1.0 / (2.0 * np.pi * np.asarray(r, dtype=float) * np.asarray(c, dtype=float))}


def sallen_key_highpass(r2: Any, r3: Any, c2: Any, c3: Any | None = None) -> dict[str, np.ndarray]:
    """``{"f0", "zeta"}`` of a unity-gain Sallen-Key high-pass.

    Denominator ``s² + s·(C2 + C3)/(R3·C2·C3) + 1/(R2·R3·C2·C3)`` (R2 to the output, R3 to
    ground), so ``f0 = 1/(2π·sqrt(R2·R3·C2·C3))`` and ``ζ = (C2 + C3)/2 · sqrt(R2/(R3·C2·C3))``.

    Parameters
    ----------
    r2, r3
        Feedback resistor (to the output) and resistor to ground, ohm.
    c2, c3
        The two series capacitors, F (``c3`` defaults to ``c2``); arrays broadcast.

    Examples
    --------
    With equal capacitors ``ζ = sqrt(R2/R3)``:

    >>> result = sallen_key_highpass(10e3, 40e3, 10e-9)
    >>> round(float(result["f0"]), 2), round(float(result["zeta"]), 6)
    (795.77, 0.5)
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
    uncommon_penalty: float = UNCOMMON_PENALTY,
) -> FilterExploration:
    names = list(grids)
    mesh = np.meshgrid(*grids.values(), indexing="ij", sparse=True)
    achieved = function(**dict(zip(names, mesh)))
    squared = np.zeros(np.broadcast_shapes(*(m.shape for m in mesh)))
    for q, target in targets.items():
        squared = squared + (achieved[q] / target - 1.0) ** 2
    error = np.sqrt(squared)
    penalty = np.zeros_like(squared)
    for name, m in zip(names, mesh):
        weight = 2.0 if name == "C" else 1.0  # the Sallen-Key's shared C stands for two parts
        penalty = penalty + weight * _uncommon(name, m)
    error = (error + float(uncommon_penalty) * penalty).ravel()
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
    capacitor_range: tuple[float, float] = (1e-9, 1e-6),
    uncommon_penalty: float = UNCOMMON_PENALTY,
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
    uncommon_penalty
        Ranking cost (as relative error) of each value outside E12 (R) or E6
        (C); with the default capacitor range 1 nF - 1 µF it keeps a free-C
        search from ranking e.g. 4.3 kΩ / 1.5 µF first.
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
    return _rank_filter("highpass-rc", function, grids, {"fc": fc}, tol, {"R": r_series, "C": c_series}, top,
                        uncommon_penalty)


def explore_sallen_key(
    *,
    f0: float,
    zeta: float,
    capacitor: float | None = None,
    series: str = "E24",
    capacitor_series: str = "E6",
    resistor_range: tuple[float, float] = (100.0, 1e6),
    capacitor_range: tuple[float, float] = (1e-9, 1e-6),
    uncommon_penalty: float = UNCOMMON_PENALTY,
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
    series, capacitor_series, resistor_range, capacitor_range, tolerances, top, uncommon_penalty
        As in :func:`explore_highpass_rc` (components ``R2``, ``R3``, ``C2``,
        ``C3``; the shared capacitor value counts twice in the penalty).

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
                          {"R": r_series, "C": c_series}, top, uncommon_penalty)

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
