"""Sensitivities, extreme-value analysis, corners, and their comparison with Monte Carlo.

* :func:`sensitivities` — ``dM / d ln x_i`` of a metric ``M`` for every
  toleranced element, by central differences with every element perturbed in
  *one* batched evaluation (rows ``x_i * exp(±h)``), or symbolically
  (``method="symbolic"``: derivatives of the symbolic transfer function of
  :mod:`circuitlab.symbolic.transfer`, for gain and phase metrics).  The
  *normalized* sensitivity depends on what the metric measures (its
  ``normalization``, see :data:`NORMALIZATIONS`):

  ==================================  ============================================
  metric                              normalized sensitivity
  ==================================  ============================================
  ``gain_db``, ``peak_db`` (dB)       ``d ln|H| / d ln x = dM/d ln x * ln(10)/20``
                                      (the classical magnitude sensitivity)
  ``phase_deg``                       ``d phase / d ln x`` in **radians** per unit
                                      relative change (= Im ``d ln H / d ln x``);
                                      a phase divided by its own value means nothing
  ``f3db``, ``f_peak``, ``f0``,       ``d ln M / d ln x = (dM/M) / (dx/x)``
  ``zeta``, ``dc_v``, custom          (NaN when ``M`` is 0)
  ==================================  ============================================
* :func:`extreme_value_analysis` — linear worst case: ``M ± sum |dM/dln x_i| * tol_i``
  (each element at the limit of its tolerance band, correlated parts combined).
* :func:`corners` — all ``2^k`` corners when ``k <= 12`` (one batch),
  otherwise the two sensitivity-signed corners.
* :func:`worst_case` — all of the above plus the first-order standard deviation
  ``sqrt(S^T Cov S)`` and, if given, the Monte Carlo extremes.
"""

from __future__ import annotations

import functools
import itertools
import math
from typing import Any

import numpy as np

from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError
from circuitlab.parallel import choose, opened, task_map
from circuitlab.tolerance.distributions import ToleranceError
from circuitlab.tolerance.evaluators import build_evaluator
from circuitlab.tolerance.metrics import GainDb, Metric, PhaseDeg
from circuitlab.tolerance.results_wc import (
    NORMALIZATIONS,
    CornerResult,
    ExtremeValueResult,
    SensitivityResult,
    WorstCaseResult,
)
from circuitlab.tolerance.sampling import ResolvedTolerances, as_tolerance_set

__all__ = [
    "SensitivityResult",
    "ExtremeValueResult",
    "CornerResult",
    "WorstCaseResult",
    "sensitivities",
    "normalize",
    "extreme_value_analysis",
    "corners",
    "worst_case",
    "MAX_EXHAUSTIVE_CORNERS",
    "NORMALIZATIONS",
]

MAX_EXHAUSTIVE_CORNERS = 12

#: corners per batch (and per task on an executor or a dask client; 4096 corners: 16 tasks)
CORNER_CHUNK = 256

@dataclass(frozen=True)
class _Problem:
    circuit: Any
    tolerances: Any
    resolved: ResolvedTolerances
    metric: Metric
    evaluator: Any


def _setup(circuit: Any, tolerances: Any, metric: Metric, method: str, ideal_opamps: bool) -> _Problem:
    if isinstance(circuit, str):
        from circuitlab.netlist.circuit import Circuit

        circuit = Circuit.from_spice(circuit)
    tolerances = as_tolerance_set(tolerances)
    resolved = tolerances.resolve(circuit)
    _check_corners(resolved)
    evaluator = build_evaluator(
        circuit, resolved, node=metric.node, reference=metric.reference, source=metric.source,
        method="mna" if metric.domain == "dc" else method,
        frequencies=metric.validation_frequencies(), ideal_opamps=ideal_opamps)
    metric = metric.with_circuit(circuit, resolved, method="mna" if metric.domain == "dc" else method,
                                 ideal_opamps=ideal_opamps)
    return _Problem(circuit, tolerances, resolved, metric.prepare(evaluator), evaluator)


def _check_corners(resolved: ResolvedTolerances) -> None:
    """Refuse a tolerance box whose low corner takes a resistor, capacitor or inductor to ``<= 0``.

    (A wide unbounded Gaussian can be sampled, redrawing non-physical values,
    but its worst-case corner ``1 - tolerance`` is not a part value.)
    """
    from circuitlab.values import format_engineering

    low, _high = resolved.bounds()
    for j, path in enumerate(resolved.paths):
        letter = resolved.letters[j]
        if letter in "RCL" and resolved.nominal[j] > 0 and low[j] <= 0:
            law = resolved.describe()[j]["distribution"]
            value = format_engineering(resolved.nominal[j], {"R": "Ω", "C": "F", "L": "H"}[letter])
            raise ToleranceError(
                f"the low corner of {law} is {low[j] * 100:.4g} % of {value} (<= 0): corners and extreme "
                "values need every R, C and L to stay positive at the end of its band; use a tolerance below "
                "100 % or the lognormal law (--dist lognormal), or run the Monte Carlo alone (circuitlab mc)",
                element=path)


def _evaluate(problem: _Problem, factors: np.ndarray) -> np.ndarray:
    values = np.asarray(problem.metric.evaluate(problem.evaluator, np.asarray(factors, dtype=float)))
    if values.ndim != 1:
        raise AnalysisError("worst-case analysis needs a scalar metric (one value per sample)")
    return values


def sensitivities(
    circuit: Any,
    tolerances: Any,
    metric: Metric,
    *,
    step: float = 1e-4,
    method: str = "numeric",
    evaluator_method: str = "auto",
    ideal_opamps: bool = False,
) -> SensitivityResult:
    """Sensitivities of ``metric`` to every toleranced element.

    Parameters
    ----------
    circuit
        Circuit (or netlist path or text).
    tolerances
        A :class:`~circuitlab.tolerance.sampling.ToleranceSet` or what
        :func:`~circuitlab.tolerance.sampling.as_tolerance_set` accepts.
    metric
        The metric (:mod:`circuitlab.tolerance.metrics`).
    step
        Relative step ``h`` of the central differences (rows ``x * exp(±h)``).
    method
        ``"numeric"`` or ``"symbolic"`` (gain_db / phase_deg metrics; uses
        :func:`circuitlab.symbolic.transfer.transfer_function`).
    evaluator_method
        Evaluator of the numeric differences (``auto``, ``rational``, ``mna``).
    ideal_opamps
        Replace every op-amp by an ideal one.

    Returns
    -------
    SensitivityResult

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> from circuitlab.tolerance.metrics import GainDb
    >>> rc = Circuit.from_spice("rc\\nV1 in 0 ac 1\\nR1 in out 1k\\nC1 out 0 100n\\n")
    >>> at_fc = GainDb("out", frequency=1591.55)  # 1/(2 pi R C)
    >>> result = sensitivities(rc, {"R1": "1%", "C1": "5%"}, at_fc)
    >>> [round(float(s), 4) for s in result.normalized]  # d ln|H| / d ln x = -1/2 at the corner
    [-0.5, -0.5]
    """
    problem = _setup(circuit, tolerances, metric, evaluator_method, ideal_opamps)
    return _sensitivities(problem, step=step, method=method, ideal_opamps=ideal_opamps)


def _sensitivities(problem: _Problem, *, step: float, method: str, ideal_opamps: bool) -> SensitivityResult:
    k = problem.resolved.size
    metric = problem.metric
    if method == "numeric":
        if not (0 < step < 0.1):
            raise AnalysisError(f"the sensitivity step must be in (0, 0.1) (got {step})")
        factors = np.ones((2 * k + 1, k))
        for j in range(k):
            factors[1 + 2 * j, j] = math.exp(step)
            factors[2 + 2 * j, j] = math.exp(-step)
        values = _evaluate(problem, factors)
        nominal = float(values[0])
        derivative = (values[1::2] - values[2::2]) / (2 * step)
    elif method == "symbolic":
        nominal = float(_evaluate(problem, np.ones((1, k)))[0])
        derivative = _symbolic_derivatives(problem, ideal_opamps)
        step = None
    else:
        raise AnalysisError(f"unknown sensitivity method {method!r} (use numeric or symbolic)")
    normalization = getattr(metric, "normalization", "relative")
    normalized = normalize(np.asarray(derivative, dtype=float), nominal, normalization)
    return SensitivityResult(metric.name, metric.unit, problem.resolved.paths, nominal,
                             np.asarray(derivative, dtype=float), normalized, method, step, normalization)


def normalize(derivative: np.ndarray, nominal: float, normalization: str) -> np.ndarray:
    """Normalized sensitivities from ``dM / d ln x`` (see :data:`NORMALIZATIONS`).

    Parameters
    ----------
    derivative
        ``dM / d ln x`` per element, in the metric's unit.
    nominal
        The metric's nominal value ``M``.
    normalization
        ``"relative"``: ``derivative / M`` (NaN when ``M`` is 0 or not finite);
        ``"db"``: ``derivative * ln(10) / 20`` (``M`` is ``20 log10 |q|``);
        ``"phase_deg"``: ``radians(derivative)``.

    Returns
    -------
    numpy.ndarray

    Examples
    --------
    >>> normalize(np.array([20 / np.log(10)]), 36.0, "db")   # a 1:1 change of |H|
    array([1.])
    >>> normalize(np.array([2.0]), 4.0, "relative"), normalize(np.array([180.0]), 10.0, "phase_deg")
    (array([0.5]), array([3.14159265]))
    """
    derivative = np.asarray(derivative, dtype=float)
    if normalization == "db":
        return derivative * (math.log(10.0) / 20.0)
    if normalization == "phase_deg":
        return np.radians(derivative)
    if normalization != "relative":
        raise AnalysisError(f"unknown normalization {normalization!r} (use {', '.join(NORMALIZATIONS)})")
    if nominal == 0 or not math.isfinite(nominal):
        return np.full(derivative.shape, np.nan)
    return derivative / nominal


def _symbolic_derivatives(problem: _Problem, ideal_opamps: bool) -> np.ndarray:
    """d(gain_db or phase_deg)/d ln x from the symbolic transfer function."""
    from circuitlab.symbolic.transfer import transfer_function

    metric = problem.metric
    if not isinstance(metric, (GainDb, PhaseDeg)):
        raise AnalysisError("symbolic sensitivities are available for gain_db and phase_deg metrics")
    if any(letter == "param" for letter in problem.resolved.letters):
        raise AnalysisError("symbolic sensitivities need element tolerances (not .param)")
    result = transfer_function(problem.circuit, node=metric.node, reference=metric.reference,
                               source=metric.source, symbolic=True, ideal_opamps=ideal_opamps)
    from circuitlab.symbolic.sensitivity import sensitivity as symbolic_sensitivity

    # one symbolic sensitivity: circuitlab.symbolic.sensitivity differentiates the transfer function
    derivatives = []
    for path in problem.resolved.paths:
        if isinstance(metric, GainDb):
            item = symbolic_sensitivity(result, path, "magnitude", frequency=metric.frequency, symbolic=False)
            derivatives.append(20 / math.log(10) * float(item.value))
        else:
            item = symbolic_sensitivity(result, path, "H", frequency=metric.frequency, symbolic=False)
            derivatives.append(math.degrees(complex(item.value).imag))
    return np.array(derivatives)


def _eva(sensitivity: SensitivityResult, resolved: ResolvedTolerances) -> ExtremeValueResult:
    low_factor, high_factor = resolved.bounds()
    down = sensitivity.derivative * np.log(low_factor)
    up = sensitivity.derivative * np.log(high_factor)
    low = sensitivity.nominal_value + float(np.sum(np.minimum(down, up)))
    high = sensitivity.nominal_value + float(np.sum(np.maximum(down, up)))
    return ExtremeValueResult(sensitivity.nominal_value, low, high,
                              {p: (float(d), float(u)) for p, d, u in zip(resolved.paths, down, up)})


def extreme_value_analysis(circuit: Any, tolerances: Any, metric: Metric, *, step: float = 1e-4,
                           method: str = "auto", ideal_opamps: bool = False) -> ExtremeValueResult:
    """Linear worst case from the sensitivities and the tolerance bands.

    Parameters
    ----------
    circuit, tolerances, metric
        As for :func:`sensitivities`.
    step
        Relative step of the numeric sensitivities.
    method
        Evaluator (``auto``, ``rational``, ``mna``).
    ideal_opamps
        Replace every op-amp by an ideal one.

    Returns
    -------
    ExtremeValueResult

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> from circuitlab.tolerance.metrics import GainDb
    >>> rc = Circuit.from_spice("rc\\nV1 in 0 ac 1\\nR1 in out 1k\\nC1 out 0 100n\\n")
    >>> at_fc = GainDb("out", frequency=1591.55)  # 1/(2 pi R C)
    >>> bounds = extreme_value_analysis(rc, {"R1": "1%", "C1": "5%"}, at_fc)
    >>> round(bounds.low - bounds.nominal_value, 3)  # -(20/ln 10)/2 * (ln 1.01 + ln 1.05)
    -0.255
    """
    problem = _setup(circuit, tolerances, metric, method, ideal_opamps)
    return _eva(_sensitivities(problem, step=step, method="numeric", ideal_opamps=ideal_opamps),
                problem.resolved)


def _evaluate_rows(problem: _Problem, factors: np.ndarray) -> np.ndarray:
    """The metric of a block of corners (module level: picklable for pools and dask)."""
    return _evaluate(problem, factors)


def _evaluate_corners(problem: _Problem, factors: np.ndarray, target: Any) -> np.ndarray:
    # the same blocks wherever they run: a batch's last bits can depend on its size
    blocks = [factors[start:start + CORNER_CHUNK] for start in range(0, len(factors), CORNER_CHUNK)]
    with task_map(target) as mapped:
        return np.concatenate(list(mapped(functools.partial(_evaluate_rows, problem), blocks)))


def _corners(problem: _Problem, derivative: np.ndarray | None, nominal: float,
             target: Any = None) -> CornerResult:
    resolved = problem.resolved
    k = resolved.size
    low_factor, high_factor = resolved.bounds()
    if k <= MAX_EXHAUSTIVE_CORNERS:
        signs = np.array(list(itertools.product((0, 1), repeat=k)), dtype=bool)
        exhaustive = True
    else:
        if derivative is None:
            raise AnalysisError("more than 12 toleranced elements: corners need the sensitivities")
        up = derivative >= 0
        signs = np.array([~up, up])
        exhaustive = False
    factors = np.where(signs, high_factor, low_factor)
    values = _evaluate_corners(problem, factors, target)
    finite = np.where(np.isfinite(values), values, np.nan)
    low_index = int(np.nanargmin(finite))
    high_index = int(np.nanargmax(finite))

    def corner(index: int) -> dict[str, str]:
        return {p: ("+" if signs[index, j] else "-") for j, p in enumerate(resolved.paths)}

    return CornerResult(nominal, float(values[low_index]), float(values[high_index]),
                        corner(low_index), corner(high_index), exhaustive, int(values.size), values,
                        resolved.paths, signs)


def corners(circuit: Any, tolerances: Any, metric: Metric, *, method: str = "auto",
            ideal_opamps: bool = False, executor: Any = None, client: Any = None) -> CornerResult:
    """Metric at the tolerance-box corners (all ``2^k`` when ``k <= 12``).

    With more elements only the two corners the sensitivities point to are
    evaluated.

    Parameters
    ----------
    circuit, tolerances, metric
        As for :func:`sensitivities`.
    method
        Evaluator (``auto``, ``rational``, ``mna``).
    ideal_opamps
        Replace every op-amp by an ideal one.
    executor, client
        Where blocks of :data:`CORNER_CHUNK` corners run (as for
        :func:`~circuitlab.tolerance.montecarlo.monte_carlo`); the values equal
        the serial ones.

    Returns
    -------
    CornerResult

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> from circuitlab.tolerance.metrics import GainDb
    >>> rc = Circuit.from_spice("rc\\nV1 in 0 ac 1\\nR1 in out 1k\\nC1 out 0 100n\\n")
    >>> at_fc = GainDb("out", frequency=1591.55)  # 1/(2 pi R C)
    >>> box = corners(rc, {"R1": "1%", "C1": "5%"}, at_fc)
    >>> box.count, box.low_corner  # 2^2 corners; the largest R C is the lowest gain
    (4, {'R1': '+', 'C1': '+'})
    """
    target = choose(executor, client)
    problem = _setup(circuit, tolerances, metric, method, ideal_opamps)
    k = problem.resolved.size
    derivative = None
    if k > MAX_EXHAUSTIVE_CORNERS:
        derivative = _sensitivities(problem, step=1e-4, method="numeric",
                                    ideal_opamps=ideal_opamps).derivative
    nominal = float(_evaluate(problem, np.ones((1, k)))[0])
    with opened(target) as target:
        return _corners(problem, derivative, nominal, target)


def worst_case(
    circuit: Any,
    tolerances: Any,
    metric: Metric,
    *,
    step: float = 1e-4,
    sensitivity_method: str = "numeric",
    method: str = "auto",
    monte_carlo: Any = None,
    seed: int | None = None,
    ideal_opamps: bool = False,
    executor: Any = None,
    client: Any = None,
) -> WorstCaseResult:
    """Sensitivities, EVA, corners and linear statistics of ``metric``.

    Parameters
    ----------
    circuit, tolerances, metric
        As for :func:`sensitivities`.
    step
        Relative step of the numeric sensitivities.
    sensitivity_method
        ``"numeric"`` or ``"symbolic"`` (see :func:`sensitivities`).
    method
        Evaluator (``auto``, ``rational``, ``mna``).
    monte_carlo
        A :class:`~circuitlab.tolerance.montecarlo.MonteCarloResult` to
        compare with, or a sample count to run one (with ``seed``).
    seed
        Seed of that Monte Carlo run (default: fresh, recorded).
    ideal_opamps
        Replace every op-amp by an ideal one.
    executor, client
        Where the corners (blocks of :data:`CORNER_CHUNK`) and the Monte Carlo
        chunks run: a :class:`concurrent.futures.Executor`, a
        ``dask.distributed.Client`` or a scheduler address (connected once).
        The sensitivities (one batch of ``2k`` rows) stay in this process.
        Results equal the serial ones bit for bit.

    Returns
    -------
    WorstCaseResult

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> from circuitlab.tolerance.metrics import GainDb
    >>> rc = Circuit.from_spice("rc\\nV1 in 0 ac 1\\nR1 in out 1k\\nC1 out 0 100n\\n")
    >>> at_fc = GainDb("out", frequency=1591.55)  # 1/(2 pi R C)
    >>> result = worst_case(rc, {"R1": "1%", "C1": "5%"}, at_fc)
    >>> round(result.corners.low, 3), round(result.eva.low, 3)
    (-3.273, -3.265)
    """
    target = choose(executor, client)
    problem = _setup(circuit, tolerances, metric, method, ideal_opamps)
    sensitivity = _sensitivities(problem, step=step, method=sensitivity_method, ideal_opamps=ideal_opamps)
    eva = _eva(sensitivity, problem.resolved)
    with opened(target) as target:
        corner = _corners(problem, sensitivity.derivative, sensitivity.nominal_value, target)
        if isinstance(monte_carlo, (int, np.integer)):
            from circuitlab.tolerance.montecarlo import monte_carlo as run

            monte_carlo = run(problem.circuit, problem.tolerances, metric, n=int(monte_carlo),
                              seed=seed, method=method, ideal_opamps=ideal_opamps, executor=target)
    covariance = problem.resolved.covariance()
    linear_std = float(np.sqrt(max(sensitivity.derivative @ covariance @ sensitivity.derivative, 0.0)))
    linear_mean = sensitivity.nominal_value + float(
        sensitivity.derivative @ np.log(problem.resolved.mean_factors()))
    summary = None
    if monte_carlo is not None:
        summary = {"n": monte_carlo.n, "mean": monte_carlo.mean, "std": monte_carlo.std,
                   "min": monte_carlo.min, "max": monte_carlo.max, "seed": monte_carlo.seed}
    return WorstCaseResult(problem.metric.name, problem.metric.label(), problem.metric.unit,
                           sensitivity.nominal_value, sensitivity, eva, corner, linear_mean,
                           linear_std, summary)
