"""Monte Carlo tolerance analysis as an array axis.

:func:`monte_carlo` draws ``n`` sets of part values (:mod:`.sampling`),
evaluates a metric (:mod:`.metrics`) for all of them in chunks through a
batched evaluator (:mod:`.evaluators`) and returns a frozen
:class:`MonteCarloResult`.

* Memory stays bounded: samples are evaluated ``chunk_size`` at a time; only
  the metric values (8 bytes per sample) are kept, plus the sampled factors
  when ``keep_values`` (default: when ``n * k <= 5e6``).  Streaming sums give
  metric/element correlations and failure drivers without the factors.
* Results depend only on ``seed``, ``n`` and the sample index: random blocks
  are fixed (:data:`~circuitlab.tolerance.sampling.RANDOM_BLOCK`) and keyed by
  block index, and the metric is evaluated one random block at a time (a
  batched evaluation's last bits depend on the batch: vectorized loop tails,
  iterations run until the whole batch converges), with chunks cut at block
  boundaries.  So any ``chunk_size`` and any ``executor`` (a
  :class:`concurrent.futures.Executor`) or dask ``client`` (a
  ``dask.distributed.Client`` or a scheduler address, :mod:`circuitlab.parallel`)
  give the same factors and metric values, bit for bit.  The seed is recorded in the result.

Examples
--------
>>> from circuitlab.netlist.circuit import Circuit
>>> from circuitlab.tolerance.metrics import GainDb
>>> rc = Circuit.from_spice("rc\\nV1 in 0 ac 1\\nR1 in out 1k\\nC1 out 0 100n\\n")
>>> result = monte_carlo(rc, {"R1": "1%", "C1": "5%"}, GainDb("out", frequency=1591.55), n=20000, seed=1)
>>> round(result.nominal_value, 3), round(result.mean, 2), result.seed
(-3.01, -3.01, 1)
"""

from __future__ import annotations

import functools
import math
import re
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

import numpy as np

from circuitlab.budgets import require_memory
from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError
from circuitlab.parallel import choose, task_map
from circuitlab.tolerance.distributions import ToleranceError
from circuitlab.tolerance.evaluators import build_evaluator
from circuitlab.tolerance.metrics import Metric
from circuitlab.tolerance.results_mc import MonteCarloResult, _moment_sums
from circuitlab.tolerance.sampling import ResolvedTolerances, as_tolerance_set

__all__ = ["MonteCarloResult", "monte_carlo", "plan_memory", "DEFAULT_CHUNK", "KEEP_VALUES_LIMIT",
           "new_seed"]

DEFAULT_CHUNK = 65536
KEEP_VALUES_LIMIT = 5_000_000


#: bytes kept per chunk besides its samples: the (start, stop) pair, the output record and its
#: streaming sums (about a dozen arrays of k floats each, counted as 16)
_CHUNK_OVERHEAD_BYTES = 1024
_CHUNK_SUMS_PER_ELEMENT = 16 * 8


def plan_memory(n: int, chunk_size: int, elements: int, *, keep: bool, values_per_sample: int = 1) -> float:
    """Bytes a Monte Carlo run keeps whatever the evaluator: samples, factors and the chunk list.

    Parameters
    ----------
    n
        Number of samples.
    chunk_size
        Samples per chunk (the chunk list has ``ceil(n / chunk_size)`` entries).
    elements
        Number of toleranced elements ``k``.
    keep
        Whether the sampled factors (``n x k`` floats) are kept.
    values_per_sample
        Metric values per sample (1 for a scalar metric).

    Returns
    -------
    float
        The estimate in bytes (a float: products of user numbers cannot overflow).

    Examples
    --------
    >>> round(plan_memory(10**6, 8192, 10, keep=False) / 2**20, 2)  # MiB: 8 MB of samples, 123 chunks
    7.9
    """
    # floats, clipped far past any budget: products of user numbers neither overflow nor wrap
    n, chunk_size, elements = (float(min(value, 10**300)) for value in (n, max(chunk_size, 1), elements))
    chunks = math.ceil(n / chunk_size)
    total = n * 8.0 * max(values_per_sample, 1)
    if keep:
        total += n * elements * 8.0
    return total + chunks * (_CHUNK_OVERHEAD_BYTES + _CHUNK_SUMS_PER_ELEMENT * elements)


def _working_bytes_per_sample(evaluator: Any, metric: Metric, elements: int) -> float:
    """Transient bytes one sample of a chunk needs while it is evaluated (an upper estimate).

    Sampling and the streaming sums hold about six ``k``-vectors per sample; the
    evaluator adds, per frequency of the metric's grid, three complex
    ``size x size`` matrices (MNA: matrix, factorization, solution) or a
    complex coefficient per term (rational).
    """
    frequencies = 1.0
    fstart, fstop = getattr(metric, "fstart", None), getattr(metric, "fstop", None)
    density = getattr(metric, "points_per_decade", None)
    if fstart and fstop and density and fstop > fstart > 0:
        frequencies = math.log10(fstop / fstart) * density + 2
    per_frequency = 16.0 * (getattr(evaluator, "terms", 0) + 4)
    if getattr(evaluator, "method", "") == "mna":
        size = evaluator.circuit.flatten().size
        per_frequency = 16.0 * 3 * max(size, 1) ** 2
    return 6 * 8.0 * max(elements, 1) + frequencies * per_frequency


def _count(number: int) -> str:
    """``1,000,000`` for a count a person reads, ``1e+300`` for one nobody could."""
    return f"{number:,}" if number < 10**15 else f"{float(number):.3g}"


def new_seed() -> int:
    """A fresh random seed (128-bit entropy from the OS) to record in a result."""
    return int(np.random.SeedSequence().entropy)


@dataclass(frozen=True)
class _ChunkOutput:
    start: int
    values: np.ndarray
    factors: np.ndarray | None
    sums: tuple[dict[str, np.ndarray], ...]  # one per random block
    redrawn: int
    bias_counts: tuple[int, ...] | None = None  # bias="auto": (nominal path, per sample)


_BATCH_SAMPLE = re.compile(r"in sample \[(\d+)[^\]]*\] of the batch")


def _numbered_globally(error: AnalysisError, start: int | None) -> AnalysisError:
    """``error`` with "sample [i] of the batch" (a chunk's numbering) as the run's sample number.

    ``start`` is the chunk's first sample, or None for the nominal circuit.
    """
    match = _BATCH_SAMPLE.search(error.message)
    if match is None:
        return error
    label = "of the nominal circuit" if start is None else f"in Monte Carlo sample {start + int(match.group(1))}"
    message = _BATCH_SAMPLE.sub(label, error.message, count=1)
    return type(error)(message, source=error.source, line=error.line, element=error.element)


def _evaluate_chunk(evaluator: Any, resolved: ResolvedTolerances, metric: Metric, seed: int,
                    keep: bool, limits: tuple[float | None, float | None] | None, shift: float,
                    bounds: tuple[int, int]) -> _ChunkOutput:
    """Draw and evaluate samples ``start .. stop - 1`` (module level: picklable for pools).

    ``start`` is a random-block boundary.  The metric and the streamed sums are
    computed one random block at a time, so a sample's batch — and the last
    bits of its value and of every sum — never depend on the chunking.
    """
    start, stop = bounds
    factors, redrawn = resolved.sample(seed, start, stop)
    block = resolved.block_size
    paths = getattr(evaluator, "bias_paths", None)  # bias="auto": which path each sample took
    parts = []
    sums = []
    split = []
    for offset in range(0, stop - start, block):
        part = factors[offset:offset + block]
        try:
            values = np.asarray(metric.evaluate(evaluator, part), dtype=float)
        except AnalysisError as error:
            raise _numbered_globally(error, start + offset) from None
        parts.append(values)
        if paths is not None:  # right after the block: the evaluator still remembers its split
            split.append(paths(part))
        if values.ndim == 1:
            sums.append(_block_sums(part, values, limits, shift))
    values = parts[0] if len(parts) == 1 else np.concatenate(parts)
    counts = None if paths is None else tuple(int(sum(c)) for c in zip(*split))
    return _ChunkOutput(start, values, np.array(factors, dtype=float) if keep else None, tuple(sums), redrawn,
                        counts)


def _bias_samples(evaluator: Any, outputs: Sequence[_ChunkOutput]) -> dict[str, int] | None:
    """``{"nominal": ..., "per_sample": ...}`` sample counts of a ``bias="auto"`` run (None otherwise)."""
    if not hasattr(evaluator, "bias_paths"):
        return None
    counts = [o.bias_counts for o in outputs if o.bias_counts is not None]
    return {"nominal": sum(c[0] for c in counts), "per_sample": sum(c[1] for c in counts)}


def _block_sums(factors: np.ndarray, values: np.ndarray,
                limits: tuple[float | None, float | None] | None, shift: float) -> dict[str, np.ndarray]:
    """Streamed sums of one random block (correlations; failure drivers with ``limits``)."""
    deviations = factors.T - 1.0  # (k, n)
    finite = np.isfinite(values)
    if finite.all():
        sums = _moment_sums(deviations, values - shift)
    else:
        sums = _moment_sums(deviations[:, finite], values[finite] - shift)
    if limits is not None:
        lower, upper = limits
        low = values < lower if lower is not None else np.zeros(values.shape, bool)
        high = values > upper if upper is not None else np.zeros(values.shape, bool)
        sums["low"] = np.array(float(low.sum()))
        sums["high"] = np.array(float(high.sum()))
        sums["nonfinite"] = np.array(float((~finite).sum()))
        sums["f_low"] = deviations[:, low].sum(axis=1)
        sums["f_high"] = deviations[:, high].sum(axis=1)
        sums["all_f"] = deviations.sum(axis=1)
        sums["all_ff"] = np.einsum("ij,ij->i", deviations, deviations)
        sums["all_count"] = np.array(float(values.size))
    return sums


def monte_carlo(
    circuit: Any,
    tolerances: Any,
    metric: Metric,
    *,
    n: int,
    seed: int | None = None,
    chunk_size: int = DEFAULT_CHUNK,
    executor: Executor | None = None,
    client: Any = None,
    method: str = "auto",
    keep_values: bool | None = None,
    limits: tuple[float | None, float | None] | None = None,
    ideal_opamps: bool = False,
    progress: Callable[[int, int], None] | None = None,
    bias: str = "auto",
) -> MonteCarloResult:
    """Monte Carlo analysis of ``metric`` over the part tolerances.

    Parameters
    ----------
    circuit
        A :class:`~circuitlab.netlist.circuit.Circuit` (or a netlist path).
    tolerances
        A :class:`~circuitlab.tolerance.sampling.ToleranceSet`, a mapping
        ``{"R*": "1%", "C*": "5%"}`` or a list of tolerance entries.
    metric
        A :class:`~circuitlab.tolerance.metrics.Metric` such as
        ``GainDb("out", frequency=10e3)``.
    n
        Number of samples.
    seed
        Seed of the random streams; ``None`` draws a fresh one (recorded in
        the result).
    chunk_size
        Samples evaluated per task (memory ~ ``chunk_size`` x a few hundred bytes),
        rounded up to a whole number of random blocks (8192 samples).
    executor
        Any :class:`concurrent.futures.Executor`; chunks are mapped over it.
        Everything sent must be picklable (custom samplers and metric
        functions: module-level functions).  Results equal the serial ones.
    client
        A ``dask.distributed.Client`` or a scheduler address ``"tcp://HOST:PORT"``
        (:func:`circuitlab.parallel.task_map`): the evaluator goes once to every
        worker, each task carries its sample range.  Results equal the serial ones.
    method
        ``"auto"``, ``"rational"`` or ``"mna"`` (see :mod:`.evaluators`).
    keep_values
        Keep the sampled factors (default: when ``n * k <= 5e6``).
    limits
        ``(lower, upper)`` specification limits; enables the yield block of
        :meth:`MonteCarloResult.to_dict` and failure drivers without kept factors.
    ideal_opamps
        Replace every op-amp with an ideal one.
    progress
        Called as ``progress(done, n)`` after every chunk.
    bias
        Small-signal values of diodes and limited op-amps in AC metrics: ``"auto"``
        (default: exact for every sample; the nominal linearization for the samples a
        batched check proves keep it, every other sample at its own operating point;
        the counts are in :attr:`MonteCarloResult.bias_samples`), ``"nominal"`` (at the
        nominal operating point, once: wrong for the samples whose bias moves, e.g. a
        stage that clips) or ``"per_sample"`` (every sample at its own operating point,
        all samples solved at once; :mod:`.batched_bias`).  DC metrics solve the
        nonlinear equations of every sample that needs it whatever ``bias`` is.

    Returns
    -------
    MonteCarloResult
    """
    started = time.perf_counter()
    n = int(n)
    if n < 1:
        raise ToleranceError(f"n must be a positive number of samples (got {n})")
    chunk_size = int(chunk_size)
    if chunk_size < 1:
        raise ToleranceError(f"chunk_size must be positive (got {chunk_size})")
    target = choose(executor, client)
    if not isinstance(metric, Metric):
        raise AnalysisError(f"metric must be a circuitlab.tolerance.metrics.Metric (got {metric!r})")
    if isinstance(circuit, (str, Path)):
        from circuitlab.netlist.circuit import Circuit

        circuit = Circuit.from_spice(circuit)
    if seed is None:
        seed = new_seed()
    seed = int(seed)
    if seed < 0:
        raise ToleranceError(f"seed must be >= 0 (got {seed})")
    resolved = as_tolerance_set(tolerances).resolve(circuit)
    keep = (n * resolved.size <= KEEP_VALUES_LIMIT) if keep_values is None else bool(keep_values)
    # everything that grows with n is refused here, before the evaluator is built
    require_memory(plan_memory(n, chunk_size, resolved.size, keep=keep),
                   f"a Monte Carlo run of {_count(n)} samples of {resolved.size} elements")
    if limits is not None:
        limits = (None if limits[0] is None else float(limits[0]),
                  None if limits[1] is None else float(limits[1]))
    evaluator = build_evaluator(
        circuit, resolved, node=metric.node, reference=metric.reference, source=metric.source,
        method="mna" if metric.domain == "dc" else method,
        frequencies=metric.validation_frequencies(), ideal_opamps=ideal_opamps,
        bias="nominal" if metric.domain == "dc" and bias == "auto" else bias)
    # a chunk is evaluated one random block at a time: the working memory is that of one block
    evaluated = min(chunk_size, n, resolved.block_size)
    require_memory(evaluated * _working_bytes_per_sample(evaluator, metric, resolved.size),
                   f"one Monte Carlo evaluation of {_count(evaluated)} samples (one random block)")
    prepared = metric.with_circuit(circuit, resolved, method="mna" if metric.domain == "dc" else method,
                                   ideal_opamps=ideal_opamps).prepare(evaluator)
    try:
        nominal_value = prepared.evaluate(evaluator, np.ones((1, resolved.size)))[0]
    except AnalysisError as error:
        raise _numbered_globally(error, None) from None
    nominal_value = float(nominal_value) if np.ndim(nominal_value) == 0 else np.asarray(nominal_value)
    shift = float(nominal_value) if np.ndim(nominal_value) == 0 and np.isfinite(nominal_value) else 0.0
    task = functools.partial(_evaluate_chunk, evaluator, resolved, prepared, seed, keep, limits, shift)
    block = resolved.block_size
    chunk_size = -(-chunk_size // block) * block  # chunks cut at block boundaries
    ranges = [(start, min(start + chunk_size, n)) for start in range(0, n, chunk_size)]
    outputs: list[_ChunkOutput] = []
    done = 0
    with task_map(target) as mapped:
        for output in mapped(task, ranges):
            outputs.append(output)
            done += output.values.shape[0]
            if progress is not None:
                progress(done, n)
    samples = outputs[0].values if len(outputs) == 1 else np.concatenate([o.values for o in outputs])
    factors = None
    if keep:
        factors = outputs[0].factors if len(outputs) == 1 else np.concatenate([o.factors for o in outputs])
    streamed: dict[str, np.ndarray] = {}
    for output in outputs:  # added block after block: the same order for any chunking
        for sums in output.sums:
            for key, value in sums.items():
                streamed[key] = streamed[key] + value if key in streamed else np.array(value, dtype=float)
    return MonteCarloResult(
        metric=prepared.name, label=prepared.label(), unit=prepared.unit, samples=samples,
        nominal_value=nominal_value, paths=resolved.paths, nominal=resolved.nominal,
        factors=factors, seed=seed, chunk_size=chunk_size, block_size=resolved.block_size,
        method=evaluator.method, redrawn=sum(o.redrawn for o in outputs),
        elapsed=time.perf_counter() - started, streamed=streamed, limits=limits,
        tolerances=tuple(resolved.describe()),
        nonlinear=tuple(f.path for f in circuit.flatten().of_kinds(lambda kind: not kind.linear)),
        bias=bias,
        bias_samples=_bias_samples(evaluator, outputs),
    )
