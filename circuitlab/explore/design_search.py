"""E-series search over the parts of any design folder, judged against its own ``[spec]``.

Parts are free, tied or fixed (:class:`SearchSpace`); every combination of the free values is one
row of a batch through the tolerance evaluators (:mod:`circuitlab.tolerance.evaluators`),
chunked under the memory budget and mapped over any :class:`concurrent.futures.Executor` with
results identical to the serial run.  Each target is measured as the design defines it; the
figure of merit (smaller is better) and each of its terms: docs/explore.md, "The figure of merit".
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import field, replace
from pathlib import Path
from typing import Any

import numpy as np

from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError, warn_numerical
from circuitlab.explore.results import DEFAULT_WEIGHTS, DesignCandidate, DesignExploration, SearchTarget
from circuitlab.explore.space import (
    COMMON_SERIES,
    DEFAULT_RANGES,
    SearchSpace,
    Variable,
    design_explore_options,
    search_space,
)
from circuitlab.netlist import registry

__all__ = [
    "DEFAULT_RANGES",
    "DEFAULT_WEIGHTS",
    "COMMON_SERIES",
    "Variable",
    "SearchSpace",
    "SearchTarget",
    "DesignCandidate",
    "DesignExploration",
    "search_space",
    "explore_design",
    "design_explore_options",
    "write_design",
]

#: relative step of the logarithmic finite differences of the sensitivities
SENSITIVITY_STEP = 1e-6
#: a batched value must equal the scalar spec evaluation of the same design to this (relative)
CROSS_CHECK_RTOL = 1e-6
#: a target is searched when its batched metric of the nominal design is this close to the spec's own
#: measurement (relative); between CROSS_CHECK_RTOL and this, a note says by how much they differ
SEARCH_NOMINAL_RTOL = 1e-4



def _window(target: Any, lower: float | None, upper: float | None, nominal: float) -> tuple[float, float]:
    if lower is not None and upper is not None:
        return 0.5 * (lower + upper), max(0.5 * (upper - lower), 1e-300)
    limit = lower if lower is not None else upper
    centre = target.target if target.target is not None else nominal
    return float(centre), max(abs(float(centre) - float(limit)), 1e-12 * max(abs(float(limit)), 1.0))


@dataclass(frozen=True)
class _Evaluation:
    """What a chunk needs to evaluate one target (picklable)."""

    evaluator: Any = None
    metric: Any = None
    formula: Any = None
    environment: Mapping[str, Any] = field(default_factory=dict)


# ------------------------------------------------------------------ the problem
@dataclass(frozen=True)
class _Problem:
    """Everything a chunk needs; module-level and picklable for process executors."""

    shape: tuple[int, ...]
    grids: tuple[np.ndarray, ...]
    variable_columns: tuple[tuple[int, ...], ...]
    nominal: np.ndarray
    paths: tuple[str, ...]
    evaluations: tuple[_Evaluation, ...]
    log_bounds: np.ndarray  # (k,) largest |ln factor| of each column's tolerance

    def combination_factors(self, flat: np.ndarray) -> np.ndarray:
        """Factors ``value / nominal`` of combinations ``flat`` (indices into the grid), shape ``(m, k)``."""
        indices = np.unravel_index(np.asarray(flat, dtype=np.int64), self.shape)
        factors = np.ones((len(flat), self.nominal.size))
        for grid, columns, index in zip(self.grids, self.variable_columns, indices):
            for column in columns:
                factors[:, column] = grid[index] / self.nominal[column]
        return factors

    def metrics(self, factors: np.ndarray) -> np.ndarray:
        """Every target for every row of ``factors``: shape ``(n, T)``."""
        columns = []
        for item in self.evaluations:
            if item.metric is not None:
                columns.append(np.asarray(item.metric.evaluate(item.evaluator, factors), dtype=float))
            else:
                env = dict(item.environment)
                for j, path in enumerate(self.paths):
                    env[path] = self.nominal[j] * factors[:, j]
                value = np.asarray(item.formula.evaluate(env), dtype=float)
                columns.append(np.broadcast_to(value, (factors.shape[0],)).copy())
        return np.stack(columns, axis=1) if columns else np.zeros((factors.shape[0], 0))


def _values_chunk(problem: _Problem, bounds: tuple[int, int]) -> np.ndarray:
    """Every target of combinations ``start .. stop - 1`` (nominal parts): shape ``(m, T)``."""
    with np.errstate(all="ignore"):
        return problem.metrics(problem.combination_factors(np.arange(*bounds)))


def _shortlist_chunk(problem: _Problem, samples: np.ndarray | None, limits: tuple[tuple[Any, Any], ...],
                     flat: np.ndarray) -> tuple[np.ndarray, ...]:
    """Figures of combinations ``flat`` (indices into the grid).

    Returns ``(d value / d ln x (m, k, T), linearized worst-case deviation (m, T),
    yield of all targets (m,), yield per target (m, T))``; the yields are over
    ``samples`` (factors ``(n, k)``, the same for every combination) and empty
    without samples.
    """
    base = problem.combination_factors(flat)
    m, k = base.shape
    step = math.log1p(SENSITIVITY_STEP)
    stacked = np.concatenate([base] + [base * np.where(np.arange(k) == j, 1 + SENSITIVITY_STEP, 1.0)
                                       for j in range(k)])
    with np.errstate(all="ignore"):
        values = problem.metrics(stacked)
        nominal = values[:m]
        derivative = np.transpose((values[m:].reshape(k, m, -1) - nominal[None]) / step, (1, 0, 2))
        deviation = np.einsum("mkt,k->mt", np.abs(derivative), problem.log_bounds)
    if samples is None:
        return derivative, deviation, np.zeros(0), np.zeros((0, nominal.shape[1]))
    n = samples.shape[0]
    rows = (base[:, None, :] * samples[None, :, :]).reshape(m * n, k)
    with np.errstate(all="ignore"):
        sampled = problem.metrics(rows).reshape(m, n, -1)
    lower = np.array([-np.inf if lo is None else lo for lo, _ in limits])
    upper = np.array([np.inf if hi is None else hi for _, hi in limits])
    ok = np.isfinite(sampled) & (sampled >= lower) & (sampled <= upper)
    return derivative, deviation, ok.all(axis=2).mean(axis=1), ok.mean(axis=1)


# ------------------------------------------------------------------ the search
def _resolve(design: Any, circuit: Any, space: SearchSpace) -> Any:
    """Tolerances of the design plus a column for every free or tied part (no own tolerance if none)."""
    from circuitlab.tolerance.designs import design_tolerances
    from circuitlab.tolerance.distributions import make_distribution
    from circuitlab.tolerance.sampling import Tolerance, ToleranceSet

    from circuitlab.tolerance.distributions import ToleranceError

    base = design_tolerances(design)
    searched = [p for v in space.variables for p in v.parts]
    try:
        known = {p.upper() for p in base.resolve(circuit).paths}
    except ToleranceError:  # no toleranced element at all: every searched part gets a column below
        known = set()
    missing = [p for p in searched if p.upper() not in known]
    placeholder = make_distribution("uniform", 1e-3)
    extended = ToleranceSet(tuple(base.items) + tuple(Tolerance(p, placeholder) for p in missing),
                            temperature=base.temperature, off_board=base.off_board)
    resolved = extended.resolve(circuit)
    individual = tuple(None if path.upper() in {m.upper() for m in missing} else law
                       for path, law in zip(resolved.paths, resolved.individual))
    return replace(resolved, individual=individual)


def _targets(design: Any, circuit: Any, resolved: Any, *, method: str,
             bias: str = "auto") -> tuple[list[SearchTarget], list[_Evaluation], list[str], list[str]]:
    from circuitlab.expressions import Expression
    from circuitlab.tolerance.evaluators import build_evaluator
    from circuitlab.tolerance.spec_limits import spec_for_metric, target_metric

    targets: list[SearchTarget] = []
    evaluations: list[_Evaluation] = []
    skipped: list[str] = []
    notes: list[str] = []
    report = design.evaluate_spec()
    environment = design.formula_environment()
    for target in design.spec.targets:
        if target.low is None and target.high is None:
            skipped.append(f"[spec.{target.name}] has no limits")
            continue
        metric = target_metric(design, target)
        if metric is not None:
            match = spec_for_metric(design, metric, only=target.name, edge_given=True)
            limit = match.limit
            if limit is None:
                reasons = "; ".join(match.skipped) or f"its {target.measure.kind} measure has no batched metric"
                if target.formula is None:
                    skipped.append(f"[spec.{target.name}] not searched: {reasons}")
                    continue
            else:
                domain_method = "mna" if limit.metric.domain == "dc" else method
                evaluator = build_evaluator(circuit, resolved, node=limit.metric.node,
                                            reference=limit.metric.reference, source=limit.metric.source,
                                            method=domain_method, frequencies=limit.metric.validation_frequencies(),
                                            ideal_opamps=limit.ideal_opamps,
                                            bias="nominal" if limit.metric.domain == "dc" and bias == "auto" else bias)
                prepared = limit.metric.with_circuit(circuit, resolved, method=domain_method,
                                                     ideal_opamps=limit.ideal_opamps).prepare(evaluator)
                nominal = float(prepared.evaluate(evaluator, np.ones((1, resolved.size)))[0])
                spec_nominal = limit.spec_nominal
                if spec_nominal is not None and math.isfinite(spec_nominal):
                    difference = abs(nominal - spec_nominal) / max(abs(spec_nominal), abs(nominal), 1e-300)
                    if difference > SEARCH_NOMINAL_RTOL:
                        reason = limit.check_nominal(nominal) or f"[spec.{target.name}] not applied"
                        if target.formula is None:
                            skipped.append(reason)
                            continue
                        notes.append(f"{reason}; its closed form {target.formula.text} is searched instead")
                        limit = None
                    elif difference > CROSS_CHECK_RTOL:
                        notes.append(f"[spec.{target.name}]: the batched metric differs from the spec's own "
                                     f"measurement of the nominal design by {difference:.1g} (relative; "
                                     "e.g. a refined versus a grid peak as the corner's reference); the "
                                     "chosen design is re-checked with the spec's measurement")
            if limit is not None:
                centre, half = _window(target, limit.lower, limit.upper, nominal)
                targets.append(SearchTarget(target.name, limit.lower, limit.upper, centre, half, limit.unit or target.unit,
                                            limit.definition, prepared.normalization))
                evaluations.append(_Evaluation(evaluator=evaluator, metric=prepared))
                continue
        if target.formula is None:
            skipped.append(f"[spec.{target.name}] has neither a measure nor a formula")
            continue
        formula = Expression.parse(target.formula.text)
        nominal = float(report[target.name].formula_value)
        centre, half = _window(target, target.low, target.high, nominal)
        targets.append(SearchTarget(target.name, target.low, target.high, centre, half, target.unit,
                                    f"formula {target.formula.text}"))
        evaluations.append(_Evaluation(formula=formula, environment=dict(environment)))
    return targets, evaluations, skipped, notes


def _pareto_mask(objectives: np.ndarray) -> np.ndarray:
    """Rows of ``objectives`` (n, d) not dominated by any other (all <=, one <)."""
    n = objectives.shape[0]
    keep = np.ones(n, dtype=bool)
    order = np.lexsort(objectives.T[::-1])
    data = objectives[order]
    kept: list[int] = []
    for i in range(n):
        row = data[i]
        dominated = False
        for j in kept:
            other = data[j]
            if np.all(other <= row) and np.any(other < row):
                dominated = True
                break
        if dominated:
            keep[order[i]] = False
        else:
            kept.append(i)
    return keep


def _board_counts(design: Any, space: SearchSpace, flat: np.ndarray, grids: Sequence[np.ndarray]) -> tuple[np.ndarray, int, np.ndarray]:
    """``(distinct R/C values per combination, part count, uncommon free values per combination)``."""
    from circuitlab.values import E_SERIES

    board = [e for e in design.circuit.elements if registry.is_a(e, registry.RESISTOR, registry.CAPACITOR) and e.name.upper() not in design.off_board]
    values = design.element_values
    searched = {p: k for k, v in enumerate(space.variables) for p in v.parts}
    indices = np.unravel_index(flat, space.shape)
    columns = []
    for element in board:
        key = element.name.upper()
        offset = 0.0 if registry.is_a(element, registry.RESISTOR) else 1.0  # a 1 kΩ resistor and a 1 kF capacitor differ
        if key in searched:
            k = searched[key]
            column = grids[k][indices[k]]
        else:
            column = np.full(flat.size, float(np.real(values.get(element.name, values.get(key, np.nan)))))
        columns.append(np.round(np.log10(np.abs(column)) * 1e4) + offset * 1e9)
    if columns:
        stacked = np.sort(np.stack(columns, axis=1), axis=1)
        distinct = 1 + np.count_nonzero(np.diff(stacked, axis=1), axis=1)
    else:
        distinct = np.zeros(flat.size)
    uncommon = np.zeros(flat.size)
    for k, variable in enumerate(space.variables):
        mantissas = np.array(E_SERIES[COMMON_SERIES[variable.letter]])
        chosen = grids[k][indices[k]]
        # + 1e-9: a value a rounding error below a power of ten reads as mantissa 1 of that decade, not 9.99...
        mantissa = chosen / 10.0 ** np.floor(np.log10(chosen) + 1e-9)
        common = np.any(np.abs(mantissa[:, None] / mantissas[None, :] - 1) < 1e-6, axis=1)
        uncommon += (~common) * len(variable.parts)
    return distinct.astype(float), len(board), uncommon


def _chunk_size(problem: _Problem, rows_per_item: int, requested: int | None, what: str) -> int:
    from circuitlab.budgets import limit, require_memory

    # a row holds its factors plus the largest frequency grid a metric evaluates (complex), with headroom
    points = 64
    for item in problem.evaluations:
        metric = item.metric
        if metric is not None and hasattr(metric, "fstart"):
            points = max(points, int(math.log10(metric.fstop / metric.fstart) * metric.points_per_decade) + 64)
        if metric is not None and hasattr(metric, "band"):
            points = max(points, int(math.log10(metric.band[1] / metric.band[0]) * 100) + 64)
    per_item = rows_per_item * (problem.nominal.size * 8 + points * 16 * 4 + 256)
    if requested is None:
        requested = max(1, min(4096, int(limit("memory") // 8 // per_item)))
    requested = int(requested)
    if requested < 1:
        raise AnalysisError("chunk_size must be >= 1")
    require_memory(requested * per_item, what)
    return requested


def explore_design(
    design: Any,
    *,
    free: Iterable[str] | str | None = None,
    fixed: Iterable[str] | str | None = None,
    tie: Any = None,
    series: Mapping[str, str] | None = None,
    ranges: Mapping[str, tuple[float, float]] | None = None,
    space: SearchSpace | None = None,
    weights: Mapping[str, float] | None = None,
    mc_samples: int = 200,
    seed: int = 1,
    shortlist: int = 40,
    top: int = 10,
    method: str = "auto",
    executor: Executor | None = None,
    chunk_size: int | None = None,
    client: Any = None,
    bias: str = "auto",
) -> DesignExploration:
    """Search the E-series values of a design's free parts against its ``[spec]``.

    Parameters
    ----------
    design
        A :class:`circuitlab.design.Design` or a design folder path.
    free, fixed, tie, series, ranges
        The search space (see :func:`search_space`); or give ``space``; without
        either, the design's ``[explore]`` table (:func:`design_explore_options`).
    space
        A :class:`SearchSpace` built beforehand.
    weights
        Weights of the figure-of-merit terms (missing ones: :data:`DEFAULT_WEIGHTS`).
    mc_samples
        Monte Carlo samples per shortlisted candidate (0: no yield; the
        ``yield`` term is then 0 and the worst-case term ranks robustness).
    seed
        Seed of the Monte Carlo samples (the same samples for every candidate).
    shortlist
        Candidates (best by the other terms) whose yield is computed, besides
        their Pareto front.
    top
        Candidates returned.
    method
        Evaluator method (``auto``, ``rational``, ``mna``).
    executor
        Any :class:`concurrent.futures.Executor`; chunks are mapped over it
        and the results are identical to the serial run.
    chunk_size
        Combinations per chunk (default: as many as fit a share of the memory budget).
    client
        A ``dask.distributed.Client`` or a scheduler address (``"tcp://HOST:PORT"``)
        instead of ``executor`` (:mod:`circuitlab.parallel`); the same results.
    bias
        Small-signal values of diodes and TL074 op-amps in AC targets: ``"auto"``
        (default, exact: the nominal design's operating point for the combinations and
        samples proved to keep its small-signal values, each other one's own),
        ``"nominal"`` (the nominal design's for all) or ``"per_sample"`` (every
        combination's and sample's own, :mod:`circuitlab.tolerance.batched_bias`).

    Examples
    --------
    >>> from circuitlab.design import load_design
    >>> result = explore_design(load_design("designs/accelerometer_rc"), free="C1", mc_samples=0)
    >>> result.best.values["C1"]
    1e-08
    """
    import time

    from circuitlab.design import load_design

    started = time.perf_counter()
    if not hasattr(design, "spec"):
        design = load_design(design)
    if space is None and free is None:
        table = design_explore_options(design)
        free = table.get("free")
        fixed = fixed if fixed is not None else table.get("fixed")
        tie = tie if tie is not None else table.get("tie")
        series = series if series is not None else table.get("series")
        ranges = ranges if ranges is not None else table.get("ranges")
        weights = weights if weights is not None else table.get("weights")
    if space is None:
        if free is None:
            raise AnalysisError(f"give free= (the parts to search), space=, or an [explore] table in {design.source}")
        space = search_space(design, free=free, fixed=fixed, tie=tie, series=series, ranges=ranges)
    unknown = set(weights or {}) - set(DEFAULT_WEIGHTS)
    if unknown:
        raise AnalysisError(f"unknown figure-of-merit term(s) {', '.join(sorted(unknown))} "
                            f"(known: {', '.join(DEFAULT_WEIGHTS)})")
    used_weights = {**DEFAULT_WEIGHTS, **{k: float(v) for k, v in (weights or {}).items()}}
    if any(not math.isfinite(v) or v < 0 for v in used_weights.values()):
        raise AnalysisError("figure-of-merit weights must be finite and >= 0")
    mc_samples, seed, shortlist, top = int(mc_samples), int(seed), int(shortlist), int(top)
    if mc_samples < 0 or seed < 0 or shortlist < 1 or top < 1:
        raise AnalysisError("mc_samples and seed must be >= 0, shortlist and top >= 1")

    circuit = design.linear_circuit()
    resolved = _resolve(design, circuit, space)
    targets, evaluations, skipped, notes = _targets(design, circuit, resolved, method=method, bias=bias)
    if not targets:
        raise AnalysisError(f"{design.name} has no [spec] target the search can measure"
                            + (f" ({'; '.join(skipped)})" if skipped else ""))
    low, high = resolved.bounds()
    log_bounds = np.maximum(np.abs(np.log(low)), np.abs(np.log(high)))
    searched_paths = {p.upper() for v in space.variables for p in v.parts}
    for j, path in enumerate(resolved.paths):
        if path.upper() in searched_paths and resolved.individual[j] is None:
            log_bounds[j] = 0.0 if not any(j in g for g, _ in resolved.commons) else log_bounds[j]
    position = {p.upper(): j for j, p in enumerate(resolved.paths)}
    grids = tuple(np.array(v.values) for v in space.variables)
    problem = _Problem(shape=space.shape, grids=grids,
                       variable_columns=tuple(tuple(position[p.upper()] for p in v.parts) for v in space.variables),
                       nominal=np.asarray(resolved.nominal, dtype=float), paths=resolved.paths,
                       evaluations=tuple(evaluations), log_bounds=log_bounds)
    total = space.size
    from circuitlab.budgets import require_memory

    require_memory(total * (resolved.size + 4) * len(targets) * 8 * 3, f"the results of {total} combinations")
    # stage 1: the nominal targets of every combination, one batch in chunks
    size = _chunk_size(problem, 1, chunk_size, "one chunk of the design search")
    bounds = [(start, min(start + size, total)) for start in range(0, total, size)]
    task = functools.partial(_values_chunk, problem)
    from circuitlab.parallel import choose, task_map

    target = choose(executor, client)
    with task_map(target) as run_map:
        nominal = np.concatenate(list(run_map(task, bounds)))
    flat = np.arange(total)
    accepts = np.stack([t.accepts(nominal[:, i]) for i, t in enumerate(targets)], axis=1)
    centres = np.array([t.centre for t in targets])
    halves = np.array([t.half_window for t in targets])
    with np.errstate(all="ignore"):
        error = np.max(np.abs(nominal - centres) / halves, axis=1)
    error = np.where(np.isfinite(error), error, np.inf)
    distinct, parts, uncommon = _board_counts(design, space, flat, grids)
    terms = {"error": error, "distinct": distinct, "parts": np.full(total, float(parts)), "uncommon": uncommon}
    # a nominal outside the spec has no yield: rank it as if its yield were 0
    pre_fom = (sum(used_weights[name] * value for name, value in terms.items())
               + used_weights["yield"] * (~accepts.all(axis=1)))
    order = np.lexsort((flat, pre_fom))
    chosen = [int(i) for i in order[:shortlist]]
    meeting = order[accepts[order].all(axis=1)][: 20 * shortlist]
    if meeting.size:
        front = meeting[_pareto_mask(np.stack([error, distinct, uncommon], axis=1)[meeting])]
        chosen += [int(i) for i in front[:200] if int(i) not in set(chosen)]
    chosen_array = np.array(chosen, dtype=np.int64)

    # stage 2 (the shortlist): sensitivities, linearized worst case and the Monte Carlo yield
    per = _chunk_size(problem, resolved.size + 1 + mc_samples, None, "one shortlist chunk of the design search")
    pieces = [chosen_array[i:i + per] for i in range(0, chosen_array.size, per)]
    samples = np.array(resolved.sample(seed, 0, mc_samples)[0]) if mc_samples > 0 else None
    limits = tuple((t.lower, t.upper) for t in targets)
    detail = functools.partial(_shortlist_chunk, problem, samples, limits)
    with task_map(target) as run_map:
        results = list(run_map(detail, pieces))
    derivative = np.concatenate([r[0] for r in results])
    deviation = np.concatenate([r[1] for r in results])
    from circuitlab.tolerance.worstcase import normalize

    sensitivity = np.full((total, len(targets)), np.nan)
    for t, target in enumerate(targets):
        if target.normalization == "relative":
            with np.errstate(all="ignore"):
                normalized = derivative[:, :, t] / nominal[chosen_array, t][:, None]
        else:
            normalized = normalize(derivative[:, :, t], 1.0, target.normalization)
        sensitivity[chosen_array, t] = np.sum(np.abs(normalized), axis=1)
    wc_low = np.full((total, len(targets)), np.nan)
    wc_high = np.full((total, len(targets)), np.nan)
    wc_low[chosen_array] = nominal[chosen_array] - deviation
    wc_high[chosen_array] = nominal[chosen_array] + deviation
    wc_ok = np.stack([t.accepts(wc_low[:, i]) & t.accepts(wc_high[:, i]) for i, t in enumerate(targets)], axis=1)
    terms["worst_case"] = 1.0 - wc_ok.mean(axis=1)
    terms["sensitivity"] = np.where(np.isfinite(sensitivity), sensitivity, np.inf).max(axis=1)
    yields = np.full(total, np.nan)
    per_target = np.full((total, len(targets)), np.nan)
    if mc_samples > 0:
        yields[chosen_array] = np.concatenate([r[2] for r in results])
        per_target[chosen_array] = np.concatenate([r[3] for r in results])
        yield_term = 1.0 - np.nan_to_num(yields)
    else:
        yield_term = (~accepts.all(axis=1)).astype(float)
    fom = sum(used_weights[name] * value for name, value in terms.items()) + used_weights["yield"] * yield_term
    final_order = chosen_array[np.lexsort((chosen_array, fom[chosen_array]))]
    # the front is drawn among the candidates whose nominal meets the spec (all of them if none does):
    # a trade-off between ways of missing the spec is no choice
    meeting = final_order[accepts[final_order].all(axis=1)]
    basis = meeting if meeting.size else final_order
    pareto_objectives = np.stack([yield_term, error, terms["sensitivity"], distinct], axis=1)[basis]
    pareto_rows = basis[_pareto_mask(pareto_objectives)]
    pareto_set = {int(i) for i in pareto_rows}

    names = [t.name for t in targets]
    indices = np.unravel_index(np.arange(total), space.shape)

    def candidate(index: int, rank: int) -> DesignCandidate:
        values = {p: float(grids[k][indices[k][index]]) for k, v in enumerate(space.variables) for p in v.parts}
        return DesignCandidate(
            rank=rank, values=values,
            achieved={n: float(nominal[index, t]) for t, n in enumerate(names)},
            worst_case={n: (float(wc_low[index, t]), float(wc_high[index, t])) for t, n in enumerate(names)},
            sensitivity={n: float(sensitivity[index, t]) for t, n in enumerate(names)},
            yield_fraction=None if np.isnan(yields[index]) else float(yields[index]),
            target_yields={} if np.isnan(yields[index]) else {n: float(per_target[index, t])
                                                               for t, n in enumerate(names)},
            terms={"yield": float(yield_term[index]), **{k: float(v[index]) for k, v in terms.items()}},
            fom=float(fom[index]), pareto=int(index) in pareto_set)

    rank_of = {int(index): position + 1 for position, index in enumerate(final_order)}
    evaluated = tuple(candidate(int(i), rank_of[int(i)]) for i in final_order)
    candidates = evaluated[:top]
    pareto = tuple(candidate(int(i), rank_of[int(i)]) for i in pareto_rows)
    cross = _cross_check(design, candidates[0], targets)
    return DesignExploration(
        design=design.name, space=space, targets=tuple(targets), skipped=tuple(skipped), notes=tuple(notes),
        weights=used_weights,
        candidates=candidates, pareto=pareto, searched=total, mc_samples=mc_samples, seed=seed,
        shortlisted=int(chosen_array.size), elapsed=time.perf_counter() - started, cross_check=cross,
        evaluated=evaluated)


def _cross_check(design: Any, best: DesignCandidate, targets: Sequence[SearchTarget]) -> float:
    """Largest relative difference between the batched values and the scalar spec of the chosen design."""
    report = design.with_values(best.values).evaluate_spec()
    worst = 0.0
    for target in targets:
        result = report[target.name]
        scalar = result.value
        if target.definition.startswith("formula"):
            scalar = result.formula_value
        if scalar is None:
            continue
        if result.target.measure is not None and result.target.measure.kind == "gain" and scalar > 0:
            scalar = 20 * math.log10(scalar)
        batched = best.achieved[target.name]
        scale = max(abs(scalar), abs(batched), 1e-300)
        worst = max(worst, abs(scalar - batched) / scale if math.isfinite(scalar) else math.inf)
    if worst > SEARCH_NOMINAL_RTOL:
        warn_numerical(f"design search of {design.name}: the batched target values of the best candidate differ "
                       f"from the design's own spec evaluation by {worst:.2g} (relative); the ranking may be off")
    return worst


def write_design(design: Any, values: Mapping[str, float], folder: Any, *, note: str = "") -> Any:
    """Write ``design`` with ``values`` as a new design folder (netlist and design.toml).

    The netlist is :meth:`Circuit.with_values` written by :meth:`Circuit.to_spice`
    (self-contained: includes and library models inlined); design.toml is
    copied with a header naming the source and the values.  An existing folder
    is refused, and so is a folder holding any input file of the design.

    Parameters
    ----------
    design
        The source :class:`circuitlab.design.Design`.
    values
        Part name -> value.
    folder
        The new folder (must not exist).
    note
        One more header line (e.g. the figure of merit).

    Returns
    -------
    pathlib.Path
        The folder written.
    """
    from circuitlab.errors import CircuitlabError
    from circuitlab.io.files import atomic_write_text, is_inside
    from circuitlab.values import format_engineering

    folder = Path(folder)
    if folder.exists():
        raise CircuitlabError(f"refusing to write the design into {folder}: it exists (choose a new folder)",
                              source=str(folder))
    for item in design.input_files:
        if is_inside(item, folder):
            raise CircuitlabError(f"refusing to write the design into {folder}: it holds the input {item}",
                                  source=str(folder))
    circuit = design.circuit.with_values(dict(values))
    text = circuit.to_spice()
    netlist_name = Path(design.netlist_path).name
    toml = Path(design.source).read_text(encoding="utf-8")
    described = ", ".join(f"{k} = {format_engineering(v, digits=4)}" for k, v in values.items())
    header = [f"# Written by circuitlab explore design from {design.source}: {described}.",
              f"# The netlist {netlist_name} is self-contained (includes and models inlined)."]
    if note:
        header.append(f"# {note}")
    folder.mkdir(parents=True)
    atomic_write_text(folder / netlist_name, text, inputs=design.input_files)
    atomic_write_text(folder / "design.toml", "\n".join(header) + "\n" + toml, inputs=design.input_files)
    return folder
