"""Families of responses over element values or ``.param`` values.

Every combination of the swept values is one entry of a numpy batch axis:
the circuit is flattened once with ``values={"R4": array, ...}`` and the
AC sweep (:func:`ac_family`) or the DC operating points (:func:`dc_family`)
are solved in one stacked call, as the Monte Carlo analyses do.

Shapes: a family over axes of lengths ``(n1, n2, ...)`` has responses of
shape ``(n1, n2, ..., n_freq)`` (AC) or ``(n1, n2, ..., n_x)`` (DC).
Blocks, tasks and why results never depend on the chunking: docs/scaling.md, "Parameter sweeps".
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor
from typing import Any

import numpy as np

from circuitlab.analysis.results_sweep import AcFamily, DcFamily, SweepAxis
from circuitlab.budgets import require, require_memory
from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError
from circuitlab.netlist.circuit import Circuit
from circuitlab.parallel import choose, task_map

__all__ = ["SweepAxis", "AcFamily", "DcFamily", "ac_family", "dc_family", "SWEEP_BLOCK", "DEFAULT_SWEEP_CHUNK"]

#: combinations solved together in one batch (fixed, so results never depend on the chunking)
SWEEP_BLOCK = 256
#: combinations per task on an executor or a dask cluster (a whole number of blocks)
DEFAULT_SWEEP_CHUNK = 4096


def _grid(axes: Sequence[SweepAxis]) -> tuple[tuple[int, ...], dict[str, np.ndarray]]:
    names = [axis.name.lower() for axis in axes]
    if len(set(names)) != len(names):
        raise AnalysisError("each name may be swept only once")
    shape = tuple(axis.values.size for axis in axes)
    if not axes:
        return (), {}
    combinations = math.prod(float(size) for size in shape)
    what = "the sweep grid " + " x ".join(f"{axis.name} ({axis.values.size})" for axis in axes)
    require("sweep_points", combinations, what)
    require_memory(combinations * len(axes) * 8.0 * 2, what)  # the mesh and its flattened copies
    mesh = np.meshgrid(*(axis.values for axis in axes), indexing="ij")
    return shape, {axis.name: grid.reshape(-1) for axis, grid in zip(axes, mesh)}


def _as_axes(axes: Sequence[SweepAxis] | Mapping[str, Any]) -> tuple[SweepAxis, ...]:
    if isinstance(axes, Mapping):
        return tuple(SweepAxis(name, values) for name, values in axes.items())
    return tuple(axes)


def ac_family(
    circuit: Circuit,
    axes: Sequence[SweepAxis] | Mapping[str, Any],
    *,
    node: str,
    reference: str | None = None,
    source: str | None = None,
    frequencies: Any = None,
    fstart: float = 1.0,
    fstop: float = 1e6,
    points_per_decade: int = 50,
    ideal_opamps: bool = False,
    executor: Executor | None = None,
    client: Any = None,
    chunk_size: int = DEFAULT_SWEEP_CHUNK,
) -> AcFamily:
    """AC responses of ``V(node)`` for every combination of the swept values.

    Parameters
    ----------
    circuit
        A linear circuit (for a design, its :meth:`~circuitlab.design.Design.linear_circuit`).
    axes
        :class:`SweepAxis` objects, or a mapping name -> values.
    node, reference, source, frequencies, fstart, fstop, points_per_decade, ideal_opamps
        As for :func:`circuitlab.analysis.ac.ac_analysis`.
    executor, client
        Where the tasks run (:func:`circuitlab.parallel.task_map`): an ``Executor``, a dask
        ``Client`` or ``"tcp://HOST:PORT"``; default this process.  Bit-identical to serial.
    chunk_size
        Combinations per task, rounded up to whole blocks of :data:`SWEEP_BLOCK`.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> rc = Circuit.from_spice("rc\\nV1 in 0 ac 1\\nR1 in out 1k\\nC1 out 0 1u\\n")
    >>> family = ac_family(rc, [SweepAxis.parse("R1=1k,2k")], node="out", frequencies=[159.15494309189535])
    >>> [round(float(x), 3) for x in family.magnitude_db[:, 0]]  # at 1/(2 pi 1k 1u): -3.01 dB, then 1/|1+2j|
    [-3.01, -6.99]
    """
    axes = _as_axes(axes)
    shape, _values = _grid(axes)
    options = dict(node=node, reference=reference, source=source, frequencies=frequencies, fstart=fstart,
                   fstop=fstop, points_per_decade=points_per_decade, ideal_opamps=ideal_opamps)
    problem = _SweepProblem(circuit, axes, options)
    parts = _run_blocks(functools.partial(_ac_chunk, problem), shape, choose(executor, client), chunk_size)
    frequency = parts[0][0]
    response = parts[0][1] if len(parts) == 1 else np.concatenate([part[1] for part in parts])
    analysis = {"circuit": circuit, "node": node, "reference": reference, "source": source,
                "ideal_opamps": ideal_opamps}
    return AcFamily(axes=axes, frequency=frequency, response=response.reshape(shape + frequency.shape),
                    node=node, title=circuit.title, metadata={"analysis": analysis})


@dataclass(frozen=True)
class _SweepProblem:
    """What a sweep task needs (picklable): the circuit, the axes and the analysis options."""

    circuit: Any
    axes: tuple[SweepAxis, ...]
    options: Mapping[str, Any]
    variable: SweepAxis | None = None

    def block_values(self, start: int, stop: int) -> dict[str, np.ndarray]:
        """Values of combinations ``start .. stop - 1`` (C order of the grid) by name."""
        axes = self.axes + ((self.variable,) if self.variable is not None else ())
        if not axes:
            return {}
        indices = np.unravel_index(np.arange(start, stop), tuple(axis.values.size for axis in axes))
        return {axis.name: axis.values[index] for axis, index in zip(axes, indices)}


def _run_blocks(task: Any, shape: tuple[int, ...], target: Any, chunk_size: int) -> list[Any]:
    """``task((start, stop))`` over the combinations in chunks of whole blocks, in order."""
    chunk_size = int(chunk_size)
    if chunk_size < 1:
        raise AnalysisError(f"chunk_size must be positive (got {chunk_size})")
    count = math.prod(shape) if shape else 1
    chunk_size = -(-chunk_size // SWEEP_BLOCK) * SWEEP_BLOCK
    ranges = [(start, min(start + chunk_size, count)) for start in range(0, count, chunk_size)]
    with task_map(target) as mapped:
        return list(mapped(task, ranges))


def _ac_chunk(problem: _SweepProblem, bounds: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies and responses ``(stop - start, n_freq)`` of a range of combinations, block by block."""
    from circuitlab.analysis.ac import ac_analysis

    start, stop = bounds
    frequency = None
    parts = []
    for first in range(start, stop, SWEEP_BLOCK):
        last = min(first + SWEEP_BLOCK, stop)
        values = problem.block_values(first, last)
        result = ac_analysis(problem.circuit, values=values or None, **problem.options)
        frequency = result.frequency
        response = np.asarray(result.response)
        parts.append(np.broadcast_to(response, (last - first,) + frequency.shape) if values
                     else response[None])
    return frequency, (parts[0] if len(parts) == 1 else np.concatenate(parts))


def dc_family(
    circuit: Circuit,
    variable: SweepAxis,
    axes: Sequence[SweepAxis] | Mapping[str, Any] = (),
    *,
    node: str,
    reference: str | None = None,
    executor: Executor | None = None,
    client: Any = None,
    chunk_size: int = DEFAULT_SWEEP_CHUNK,
) -> DcFamily:
    """DC transfer curves ``V(node)`` over ``variable`` for every combination of ``axes``.

    Linear circuits are solved as one batch, and so are those whose only nonlinearity is op-amp
    swing (the points beyond it are solved again with the limits); circuits with diodes point by point.

    Parameters
    ----------
    circuit
        The circuit (may be nonlinear).
    variable
        The swept source, ``.param`` or element of each curve (the result's last axis).
    axes
        Family axes: :class:`SweepAxis` objects or a mapping name -> values.
    node, reference
        Output node and its reference (default ground).
    executor, client, chunk_size
        As for :func:`ac_family`.

    Returns
    -------
    DcFamily

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> divider = Circuit.from_spice("divider\\nV1 in 0 1\\nR1 in out 1k\\nR2 out 0 1k\\n")
    >>> dc_family(divider, SweepAxis.parse("V1=0,1,2"), [SweepAxis.parse("R2=1k,3k")], node="out").output
    array([[0.  , 0.5 , 1.  ],
           [0.  , 0.75, 1.5 ]])
    """
    axes = _as_axes(axes)
    shape, _values = _grid(tuple(axes) + (variable,))
    problem = _SweepProblem(circuit, tuple(axes), {"node": node, "reference": reference}, variable)
    parts = _run_blocks(functools.partial(_dc_chunk, problem), shape, choose(executor, client), chunk_size)
    output = parts[0] if len(parts) == 1 else np.concatenate(parts)
    return DcFamily(axes=tuple(axes), variable=variable, output=output.reshape(shape), node=node,
                    title=circuit.title)


def _dc_chunk(problem: _SweepProblem, bounds: tuple[int, int]) -> np.ndarray:
    """``V(node)`` of a range of points, block by block.

    Linear circuits are solved one batch per block; circuits with diodes point by point.
    """
    from circuitlab.analysis.op import operating_point

    circuit = problem.circuit
    node, reference = problem.options["node"], problem.options["reference"]
    linear = all(kind.linear for kind in set(circuit.flatten(check=False).element_kinds))
    start, stop = bounds
    parts = []
    for first in range(start, stop, SWEEP_BLOCK):
        last = min(first + SWEEP_BLOCK, stop)
        values = problem.block_values(first, last)
        count = last - first

        def single(i: int, values: Mapping[str, np.ndarray] = values) -> float:
            sample = {k: float(v[i]) for k, v in values.items()}
            return float(operating_point(circuit, values=sample).voltage(node, reference))

        if linear:  # no diodes: one linear batch
            import warnings

            with warnings.catch_warnings():  # the clipped points are solved again below
                warnings.simplefilter("ignore")
                op = operating_point(circuit, values=values)
            output = np.array(np.broadcast_to(np.asarray(op.voltage(node, reference), dtype=float), (count,)))
            for i in np.flatnonzero(_clipped_points(op.flat, op.solution, count)):
                output[i] = single(int(i))
        else:
            output = np.array([single(i) for i in range(count)])
        parts.append(output)
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


def _clipped_points(flat: Any, solution: np.ndarray, count: int) -> np.ndarray:
    """Points (shape ``(count,)``) where a swing-limited op-amp's linear DC output is out of its swing."""
    from circuitlab.analysis.swing import outside_swing

    mask = np.zeros(count, dtype=bool)
    for clips in outside_swing(flat, solution).values():
        mask |= np.broadcast_to(clips, (count,))
    return mask
