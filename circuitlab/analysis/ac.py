"""AC small-signal analysis, vectorized over frequency (one stacked solve).

The result object is :class:`~circuitlab.analysis.results_ac.AcResult`; the grid is
:func:`~circuitlab.analysis.frequencies.frequency_grid` (both re-exported here).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from circuitlab.analysis import engines
from circuitlab.analysis.frequencies import MAX_FREQUENCIES, MAX_FREQUENCY, _frequency_array, frequency_grid
from circuitlab.analysis.linear import output_vector, prepare, solve_stacked, solve_sweep
from circuitlab.analysis.mna import assemble, unit_excitation
from circuitlab.analysis.results_ac import AcResult
from circuitlab.analysis.sparse import Pencil, is_sparse
from circuitlab.budgets import require_memory
from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError, warn_numerical
from circuitlab.netlist.circuit import Circuit, FlatCircuit

__all__ = ["frequency_grid", "AcResult", "ac_analysis", "MAX_FREQUENCIES", "MAX_FREQUENCY"]


#: node solutions up to this size are kept for the group delay (larger ones are solved again)
KEEP_SOLUTION_BYTES = 64 * 2**20
#: a single dense circuit up to this many unknowns is checked for right-half-plane natural
#: frequencies (one eigenvalue problem, ~1 ms at 100 unknowns) and warned about
STABILITY_CHECK_UP_TO = 150


def ac_analysis(
    circuit: Circuit | FlatCircuit,
    *,
    node: str,
    reference: str | None = None,
    source: str | None = None,
    frequencies: np.ndarray | None = None,
    fstart: float = 1.0,
    fstop: float = 1e6,
    points_per_decade: int = 50,
    values: Mapping[str, Any] | None = None,
    ideal_opamps: bool = False,
    engine: str = "builtin",
    timeout: float | None = None,
) -> AcResult:
    """AC response of ``V(node) - V(reference)``.

    Parameters
    ----------
    circuit
        A circuit or flattened circuit.
    node, reference
        Output node and optional reference node.
    source
        Excite only this independent source with unit amplitude; default: the
        AC values of the netlist's sources, as ngspice reports ``v(node)``.
    frequencies
        Frequencies in Hz; default the ``.ac dec`` grid of ``fstart``,
        ``fstop``, ``points_per_decade``.
    fstart, fstop, points_per_decade
        The ``.ac dec`` grid when ``frequencies`` is not given (see
        :func:`frequency_grid`; default 1 Hz to 1 MHz at 50 points per decade).
    values
        Element or ``.param`` substitutions; numpy arrays add a batch axis.
    ideal_opamps
        Replace every op-amp with an ideal one.
    engine
        ``"builtin"`` (default) or ``"ngspice"``
        (:func:`circuitlab.analysis.ngspice.ngspice_ac`): ngspice takes the
        ``.ac dec`` grid, ``values`` without arrays and ``ideal_opamps``, and
        refuses ``source`` and ``frequencies`` in one line.
    timeout
        Seconds before an ngspice run is stopped (ngspice only).

    Examples
    --------
    >>> rc = Circuit.from_spice("rc\\nV1 in 0 ac 1\\nR1 in out 1k\\nC1 out 0 1u\\n")
    >>> result = ac_analysis(rc, node="out", frequencies=[159.15494309189535])
    >>> round(float(result.magnitude_db[0]), 6)  # 10 log10(1/2) at fc = 1/(2 pi R C)
    -3.0103
    """
    if engines.check_engine(engine) == "ngspice":
        from circuitlab.analysis.ngspice import DEFAULT_TIMEOUT, ngspice_ac

        engines.refuse_options("ac_analysis", {"source": source, "frequencies": frequencies}, why={
            "source": "ngspice reports the netlist's own AC sources; give the source 'ac 1' in the netlist",
            "frequencies": "ngspice sweeps an .ac dec grid; give fstart, fstop, points_per_decade"})
        return ngspice_ac(engines.ngspice_circuit(circuit, values, "ac_analysis"), node=node,
                          reference=reference, fstart=fstart, fstop=fstop,
                          points_per_decade=points_per_decade, ideal_opamps=ideal_opamps,
                          timeout=DEFAULT_TIMEOUT if timeout is None else timeout)
    engines.refuse_options("ac_analysis", {"timeout": timeout}, engine="builtin",
                           why={"timeout": "only an ngspice run has a timeout"})
    frequency = frequency_grid(fstart, fstop, points_per_decade) if frequencies is None else _frequency_array(
        frequencies)
    flat = prepare(circuit, values=values, ideal_opamps=ideal_opamps)
    linearization = None
    dc_system = None
    notes: list[str] = []
    if not flat.is_linear:
        from circuitlab.analysis.small_signal import (
            batch_shape,
            linearize_batch,
            linearize_with_system,
            linearized_names,
        )

        # diodes and swing-limited op-amps: linearize at the OP (per sample), as ngspice's .ac
        if batch_shape(flat):
            linearization = linearize_batch(flat)
        else:
            linearization, dc_system = linearize_with_system(flat)
        linearized = linearized_names(flat, linearization)
        if linearized:
            notes.append(f"nonlinear element(s) {linearized} linearized at the DC operating point"
                         + (" of each sample" if batch_shape(flat) else ""))
    system, b, c = _small_signal_system(flat, linearization, dc_system, node, reference, source, frequency)
    omega = 2 * np.pi * frequency
    names = getattr(system, "names", None)  # the unknowns of a part of the circuit
    batch = system.batch_shape
    sparse = is_sparse(system.G)
    # sparse: one factorization at a time, the solutions (n per frequency) and their right-hand sides
    footprint = 16 * omega.size * system.size * 3.0 if sparse else \
        16 * np.prod(batch, dtype=float) * omega.size * system.size**2
    require_memory(footprint, f"the stacked AC solve ({np.prod(batch, dtype=float):,.0f} samples x "
                              f"{omega.size} frequencies x {system.size}"
                              f"{'' if sparse else '^2'} complex entries; evaluate "
                              "fewer frequencies or split the batch, as circuitlab.tolerance.monte_carlo "
                              "does)", source=flat.circuit.source)
    pencil = Pencil(system.G, system.C) if sparse else None
    G = None if sparse else system.G[..., None, :, :]
    C = None if sparse else system.C[..., None, :, :]
    s_shape = (1,) * len(batch) + (-1, 1, 1)

    def solve_at(at: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        if pencil is not None:  # one sparse LU per frequency, the column ordering computed once
            return solve_sweep(pencil, 2j * np.pi * at, rhs.reshape(-1, system.size), what="AC",
                               flat=flat, frequency=at)
        stack = G + 2j * np.pi * at.reshape(s_shape) * C
        return solve_stacked(stack, np.broadcast_to(rhs, stack.shape[:-1]), what="AC", flat=flat,
                             frequency=at, names=names)

    def solve(rhs: np.ndarray) -> np.ndarray:
        return solve_at(frequency, rhs)

    solution = solve(b[..., None, :])
    response = solution @ c
    _check_finite(response, frequency, flat)
    if not np.any(response):  # -inf dB everywhere: the output is not reached by the excitation
        output = f"V({node}{', ' + reference if reference else ''})"
        raise AnalysisError(f"{output} is exactly 0 at every frequency (-inf dB): no AC source "
                            f"reaches node {node!r}; check the node name and which source has an "
                            "'ac' value", source=flat.circuit.source)

    if not sparse and not batch and system.size <= STABILITY_CHECK_UP_TO:
        _warn_if_unstable(system.G, system.C, node, reference)
    kept = solution if solution.nbytes <= KEEP_SOLUTION_BYTES else None
    solver = StackedAcSolver(flat=flat, G=system.G, C=system.C, b=b, c=c, frequency=frequency,
                             node=node, reference=reference, source=source,
                             linearization=linearization, solution=kept, pencil=pencil, names=names)
    metadata: dict[str, Any] = {"engine": "builtin", "notes": tuple(notes)}
    if linearization is not None:
        metadata["linearization"] = linearization
    return AcResult(frequency=frequency, response=response, node=node, reference=reference,
                    source=source, title=flat.circuit.title, metadata=metadata, solver=solver)


@dataclass(frozen=True, eq=False)
class StackedAcSolver:
    """The small-signal equations ``(G + sC) x = b``, ``H = c x`` behind a built-in :class:`AcResult`.

    Attributes
    ----------
    flat
        The flattened circuit (for located errors and the poles and zeros).
    G, C, b, c
        MNA matrices (shape ``batch + (n, n)``), excitation and output vectors.
    frequency
        The result's frequency grid (Hz).
    node, reference, source
        What the response is, as in :func:`ac_analysis`.
    linearization
        Nonlinear devices' small-signal values at the operating point, or ``None``.
    solution
        The node solution on the grid, kept when small enough for the derivative.
    pencil
        The sparse pencil ``G + sC`` of a large circuit (its column ordering reused), or
        ``None`` for dense (and batched) matrices.
    names
        Labels of the unknowns of ``G`` when they are a part of the circuit's (the components
        that reach the output), else ``None``.
    """

    flat: FlatCircuit
    G: np.ndarray
    C: np.ndarray
    b: np.ndarray
    c: np.ndarray
    frequency: np.ndarray
    node: str
    reference: str | None = None
    source: str | None = None
    linearization: Mapping[str, Any] | None = None
    solution: np.ndarray | None = None
    pencil: Any = None
    names: tuple[str, ...] | None = None

    def _solve(self, frequency: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        if self.pencil is not None:  # one sparse LU per frequency, the column ordering computed once
            return solve_sweep(self.pencil, 2j * np.pi * frequency, rhs.reshape(-1, self.G.shape[-1]),
                               what="AC", flat=self.flat, frequency=frequency)
        batch = self.G.shape[:-2]
        s_shape = (1,) * len(batch) + (-1, 1, 1)
        stack = self.G[..., None, :, :] + 1j * (2 * np.pi * frequency).reshape(s_shape) * self.C[..., None, :, :]
        return solve_stacked(stack, np.broadcast_to(rhs, stack.shape[:-1]), what="AC", flat=self.flat,
                             frequency=frequency, names=self.names)

    def evaluate(self, frequencies: np.ndarray) -> np.ndarray:
        """The exact response at any frequencies (0 included): the -3 dB root finding refines on it."""
        at = np.atleast_1d(np.asarray(frequencies, dtype=float))
        return self._solve(at, self.b[..., None, :]) @ self.c

    def derivative(self) -> np.ndarray:
        """``dH/ds = -c (G + sC)^-1 C x`` with ``x = (G + sC)^-1 b`` on the grid: one more stacked solve."""
        x = self.solution if self.solution is not None else self._solve(self.frequency, self.b[..., None, :])
        if self.pencil is not None:
            capacitive = (self.C @ x.T).T
        else:
            capacitive = np.einsum("...ij,...j->...i", self.C[..., None, :, :], x)
        return -(self._solve(self.frequency, capacitive) @ self.c)

    def zpk(self) -> tuple[np.ndarray, np.ndarray, float]:
        """Zeros, poles (rad/s) and gain (see :func:`~circuitlab.analysis.linear.transfer_function_zpk`)."""
        from circuitlab.analysis.linear import transfer_function_zpk

        if self.G.ndim > 2:
            raise AnalysisError("zpk() of a batch: analyse one sample at a time (values without arrays)")
        return transfer_function_zpk(self.flat, self.node, reference=self.reference, source=self.source,
                                     values=self.linearization)


def _small_signal_system(flat: FlatCircuit, linearization: Mapping[str, Any] | None, dc_system: Any,
                         node: str, reference: str | None, source: str | None,
                         frequency: np.ndarray) -> tuple[Any, np.ndarray, np.ndarray]:
    """``(system, b, c)``: the AC matrices, excitation and output vector to solve.

    Of a board of independent channels only the channels that reach the output: for a nonlinear
    circuit those found from its DC system (:func:`_output_circuit`, assembled alone), for a
    linear one those of the dense matrices (:func:`_output_part`); else the whole circuit.
    """
    if dc_system is not None:
        part = _output_circuit(flat, dc_system, linearization, node, reference)
        if part is not None:
            sub, sub_linearization = part
            known = source is None or any(f.path.lower() == source.lower() for f in sub.sources)
            if known:
                system = assemble(sub, sub_linearization, sparse=None)
                b = system.pad(unit_excitation(sub, source)) if source is not None else system.b_ac
                if np.any(b):
                    c = system.pad(output_vector(sub, node, reference))
                    return _Part(G=system.G, C=system.C, names=_unknown_names(system)), b, c
    split = _may_split(flat)  # to solve only the components that reach the output
    system = assemble(flat, linearization, sparse=None)
    b = system.pad(unit_excitation(flat, source)) if source is not None else system.b_ac
    if not np.any(b):
        raise AnalysisError("no AC excitation: give a source an 'ac 1' value or name one with source=",
                            source=flat.circuit.source)
    c = system.pad(output_vector(flat, node, reference))  # zero at devices' internal nodes
    if split and not system.batch_shape:
        part = _output_part(system, b, c, frequency)
        if part is not None:
            return part
    return system, b, c


def _unknown_names(system: Any) -> tuple[str, ...]:
    """Labels of the unknowns of an assembled system: the flat circuit's, then its internal nodes."""
    unknowns = list(system.flat.unknown_names) + [""] * len(system.internal_nodes)
    for name, index in system.internal_nodes.items():
        unknowns[index] = f"v({name})"
    return tuple(unknowns)


def _output_circuit(flat: FlatCircuit, dc_system: Any, linearization: Mapping[str, Any] | None,
                    node: str, reference: str | None) -> tuple[FlatCircuit, dict[str, Any]] | None:
    """The elements of the independent components that hold the output, as a circuit of their own.

    The components are those of the DC system's stamps, its capacitances and its devices
    (:func:`circuitlab.analysis.nonlinear.element_components`): what couples the AC equations
    of a linearized circuit.  None when that is unknown, an element spans two components (a
    current source between channels), an element kept has a node outside them, or the part is
    :data:`~circuitlab.analysis.sparse.SPARSE_FROM` unknowns or more.  The other components are
    not solved: their DC operating point was, and they do not reach ``V(node)``.
    """
    from dataclasses import replace

    from circuitlab.analysis.nonlinear import element_components
    from circuitlab.analysis.sparse import SPARSE_FROM

    found = element_components(dc_system)
    if found is None:
        return None
    labels, element_label = found
    reached = np.zeros(labels.size + 1, dtype=bool)
    reached[labels[np.flatnonzero(output_vector(flat, node, reference))]] = True
    nodes = [name for index, name in enumerate(flat.nodes) if reached[labels[index]]]
    kept = [element for element, label in zip(flat.elements, element_label) if label >= 0 and reached[label]]
    if len(kept) == len(flat.elements):
        return None
    inside = {name.lower() for name in nodes}
    for element in kept:
        if any(flat.node(name) >= 0 and name.lower() not in inside for name in element.nodes):
            return None
    sub = replace(flat, elements=tuple(kept), nodes=tuple(nodes))
    if sub.size >= SPARSE_FROM:
        return None
    paths = {element.path.lower() for element in kept}
    return sub, {path: value for path, value in (linearization or {}).items() if path in paths}


#: circuits of this many unknowns at most are looked at for the independent components that do
#: not reach the output (a board's other channels): on the pattern of their sparse matrices, and
#: the components kept are solved dense
SPLIT_UP_TO = 1024


def _may_split(flat: FlatCircuit) -> bool:
    """Whether the AC system of ``flat`` is split (:func:`_output_part`): one that takes the
    sparse path (:data:`circuitlab.analysis.sparse.SPARSE_FROM` unknowns or more) and is small
    enough for the dense matrices of its other components."""
    from circuitlab.analysis.sparse import use_sparse

    return use_sparse(flat.size) and flat.size <= SPLIT_UP_TO


@dataclass(frozen=True)
class _Part:
    """The AC matrices of the components that reach the output (what :func:`ac_analysis` reads)."""

    G: np.ndarray
    C: np.ndarray
    names: tuple[str, ...]
    batch_shape: tuple[int, ...] = ()

    @property
    def size(self) -> int:
        return self.G.shape[-1]


def _output_part(system: Any, b: np.ndarray, c: np.ndarray,
                 frequency: np.ndarray) -> tuple[_Part, np.ndarray, np.ndarray] | None:
    """``(G + sC) x = b`` and ``c x`` on the independent components that hold the output.

    ``G + sC`` is block diagonal over the components of the graph of its entries; the response
    ``c x`` reads only the components where ``c`` is nonzero, so the other ones (a board's
    other channels) need not be solved.  They are solved once, at the first frequency, so
    that a singular or overflowing one is still reported as for the whole system.  None when
    the output's components are :data:`~circuitlab.analysis.sparse.SPARSE_FROM` unknowns or
    more (the sparse path is then faster) or another component does not solve.
    """
    from circuitlab.analysis.components import Blocks
    from circuitlab.netlist.flatten import component_labels
    from circuitlab.analysis.csc import CscMatrix
    from circuitlab.analysis.sparse import SPARSE_FROM

    G, C = system.G, system.C
    if isinstance(G, CscMatrix):  # the entries other than zero, as the dense pattern below has them
        kept = [(matrix.indices[matrix.data != 0], matrix.column_of_entries()[matrix.data != 0])
                for matrix in (G, C)]
        rows, columns = (np.concatenate(part) for part in zip(*kept))
    else:
        pattern = G != 0
        pattern |= C != 0
        rows, columns = np.nonzero(pattern)
    labels = component_labels(system.size, rows, columns)
    reached = np.zeros(system.size + 1, dtype=bool)
    reached[labels[np.flatnonzero(c)]] = True
    reached = reached[labels]
    keep = np.flatnonzero(reached)
    if keep.size >= SPARSE_FROM:
        return None  # one large component: the sparse system as it is
    if isinstance(G, CscMatrix):  # a small part (SPLIT_UP_TO unknowns at most): dense from here
        G, C = G.toarray(), C.toarray()
    others = np.flatnonzero(~reached)
    if others.size:
        rest = Blocks.from_labels(labels, others)
        s = 2j * np.pi * frequency[0]
        matrices = [g + s * q for g, q in zip(rest.gather(G), rest.gather(C))]
        try:
            with np.errstate(all="ignore"):
                x = rest.solve(matrices, b)
        except np.linalg.LinAlgError:
            return None
        if not np.all(np.isfinite(x[others])):
            return None
    unknowns = _unknown_names(system)
    block = np.ix_(keep, keep)
    return _Part(G=G[block], C=C[block], names=tuple(unknowns[k] for k in keep)), b[keep], c[keep]


def _warn_if_unstable(G: np.ndarray, C: np.ndarray, node: str, reference: str | None) -> None:
    """Warn when the equations behind ``V(node)`` have natural frequencies in the right half-plane."""
    from circuitlab.analysis.stability import right_half_plane_roots

    roots = right_half_plane_roots(np.asarray(G, dtype=float), np.asarray(C, dtype=float))
    if roots.size:
        first = roots[np.argmax(roots.real)]
        output = f"V({node}{', ' + reference if reference else ''})"
        warn_numerical(
            f"the circuit behind {output} is unstable: {roots.size} natural frequenc"
            f"{'y lies' if roots.size == 1 else 'ies lie'} in the right half-plane (the fastest growing "
            f"at {abs(first) / (2 * np.pi):.4g} Hz, as exp({first.real:.4g} t)); this AC response, like "
            "ngspice's, describes no steady state: the circuit oscillates or latches")


def _check_finite(response: np.ndarray, frequency: np.ndarray, flat: FlatCircuit) -> None:
    """A one-line error naming the first frequency where the AC solution is not finite."""
    bad = ~np.isfinite(response)
    if not bad.any():
        return
    per_frequency = bad.reshape(-1, frequency.size).any(axis=0)
    first = float(frequency[np.flatnonzero(per_frequency)[0]])
    raise AnalysisError(f"the AC solution is not finite at f = {first:g} Hz "
                        f"({int(per_frequency.sum())} of {frequency.size} frequencies): the matrix "
                        "is numerically singular there (check element values that cancel)",
                        source=flat.circuit.source)
