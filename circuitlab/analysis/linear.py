"""Shared pieces of the linear analyses: circuit preparation, output selection, solves."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from circuitlab.errors import AnalysisError, warn_numerical
from circuitlab.netlist.circuit import Circuit, FlatCircuit
from circuitlab.netlist.elements import OpAmp

__all__ = ["prepare", "output_vector", "solve_stacked", "ideal_opamp_circuit", "transfer_function_zpk"]

CONDITION_LIMIT = 1e13


def ideal_opamp_circuit(circuit: Circuit) -> Circuit:
    """The circuit with every library op-amp replaced by an ideal (nullor) one.

    Parameters
    ----------
    circuit
        Circuit whose :class:`~circuitlab.netlist.elements.OpAmp` elements (top
        level and inside subcircuits) get ``level="ideal"``.

    Returns
    -------
    Circuit
        A new circuit; the argument is unchanged.
    """
    def convert(elements):
        return tuple(replace(e, level="ideal") if isinstance(e, OpAmp) else e for e in elements)

    return replace(
        circuit,
        elements=convert(circuit.elements),
        subcircuits=tuple(replace(s, elements=convert(s.elements)) for s in circuit.subcircuits),
    )


def prepare(
    circuit: Circuit | FlatCircuit,
    *,
    values: Mapping[str, Any] | None = None,
    ideal_opamps: bool = False,
) -> FlatCircuit:
    """Flatten ``circuit`` (numeric domain) unless it already is flat.

    Parameters
    ----------
    circuit
        Circuit, or an already flattened circuit (returned as is when no
        ``values`` or ``ideal_opamps`` are asked for; otherwise its circuit is
        flattened again).
    values
        Element path or ``.param`` substitutions (arrays give a batch axis).
    ideal_opamps
        Replace every op-amp by an ideal one first (:func:`ideal_opamp_circuit`).

    Returns
    -------
    FlatCircuit
    """
    if isinstance(circuit, FlatCircuit):
        if values or ideal_opamps:
            circuit = circuit.circuit
        else:
            return circuit
    if any(card.split(None, 1)[0].lower() in (".temp", ".options", ".option", ".opt")
           for card in getattr(circuit, "directives", ()) if card.strip()):
        from circuitlab.analysis.directives import simulation_temperature

        simulation_temperature(circuit)  # a list of temperatures is refused even without diodes
    if ideal_opamps:
        circuit = ideal_opamp_circuit(circuit)
    return circuit.flatten(values)


def output_vector(flat: FlatCircuit, node: str, reference: str | None = None) -> np.ndarray:
    """Selector ``c`` with ``c @ x = V(node) - V(reference)``.

    Parameters
    ----------
    flat
        The flattened circuit (defines the unknown vector ``x``).
    node
        Output node.
    reference
        Reference node (default ground).

    Returns
    -------
    numpy.ndarray
        Real vector of length ``flat.size``.

    Raises
    ------
    circuitlab.errors.TopologyError
        For an unknown node (the message names the netlist).
    circuitlab.errors.AnalysisError
        When the output is identically zero (both nodes ground or the same).
    """
    c = np.zeros(flat.size)
    index = flat.node(node)
    if index >= 0:
        c[index] += 1
    if reference is not None:
        ref = flat.node(reference)
        if ref >= 0:
            c[ref] -= 1
    if not c.any():
        raise AnalysisError(f"output V({node}{', ' + reference if reference else ''}) is identically zero")
    return c


def solve_stacked(matrices: np.ndarray, rhs: np.ndarray, *, what: str,
                  flat: FlatCircuit | None = None, frequency: np.ndarray | None = None) -> np.ndarray:
    """Solve a stack of small systems at once; singular or ill-conditioned ones are reported.

    Parameters
    ----------
    matrices
        Array of shape ``stack + (n, n)`` (real or complex).
    rhs
        Right-hand sides, shape ``stack + (n,)`` (broadcast against ``matrices``).
    what
        Name of the system for messages (``"AC"``, ``"DC"``).
    flat
        The circuit the matrices belong to, if known: a singular matrix is then
        reported with the netlist file and the names of the unknowns it leaves
        undetermined (``v(out)``, ``i(V1)``).
    frequency
        Frequencies in Hz of the last stack axis (an AC sweep), if any: the
        message then says at which frequencies the matrix is singular.

    Returns
    -------
    numpy.ndarray
        Solutions, shape ``stack + (n,)``.

    Raises
    ------
    circuitlab.errors.AnalysisError
        When a matrix is singular (one line: the file, and with ``flat`` /
        ``frequency`` the frequency, sample and unknowns concerned).  An
        ill-conditioned one (condition number of the equilibrated matrix above
        1e13, checked on a sample of the stack for n <= 200) emits a
        :class:`~circuitlab.errors.NumericalWarning`.
    """
    try:
        solution = np.linalg.solve(matrices, rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        raise AnalysisError(_singular_message(matrices, what, flat, frequency),
                            source=flat.circuit.source if flat is not None else None) from None
    if matrices.shape[-1] <= 200:
        worst = _worst_condition(matrices)
        if not np.isfinite(worst) or worst > CONDITION_LIMIT:
            warn_numerical(
                f"the {what} matrix is ill-conditioned (condition number {worst:.3g} > "
                f"{CONDITION_LIMIT:.0e}): results may have lost most of their digits"
            )
    return solution


def _equilibrated(stack: np.ndarray) -> np.ndarray:
    """Row- then column-equilibrated copies of a stack of matrices (zero rows/columns kept)."""
    rows = np.abs(stack).max(axis=-1, keepdims=True)
    rows[rows == 0] = 1.0
    scaled = stack / rows
    columns = np.abs(scaled).max(axis=-2, keepdims=True)
    columns[columns == 0] = 1.0
    return scaled / columns


def _singular_message(matrices: np.ndarray, what: str, flat: FlatCircuit | None,
                      frequency: np.ndarray | None) -> str:
    """One line saying where (frequency, sample) a stacked matrix is singular and what it leaves free."""
    message = f"the {what} matrix is singular"
    advice = "check for floating nodes, loops of sources, or element values that cancel (negative resistors)"
    n = matrices.shape[-1]
    stack_shape = matrices.shape[:-2]
    stack = matrices.reshape(-1, n, n)
    count = stack.shape[0]
    if count == 0 or n == 0:
        return f"{message}: {advice}"
    smallest = np.empty(count)
    for start in range(0, count, 4096):
        values = np.linalg.svd(_equilibrated(stack[start:start + 4096]), compute_uv=False)
        largest = values[..., 0]
        smallest[start:start + 4096] = np.where(largest > 0, values[..., -1] / np.where(
            largest > 0, largest, 1.0), 0.0)
    singular = smallest <= 64 * n * np.finfo(float).eps
    if not singular.any():
        singular = smallest == smallest.min()
    first = int(np.flatnonzero(singular)[0])
    where = []
    index = np.unravel_index(first, stack_shape) if stack_shape else ()
    if frequency is not None and stack_shape and stack_shape[-1] == np.size(frequency):
        per_frequency = singular.reshape(stack_shape).reshape(-1, stack_shape[-1]).any(axis=0)
        f = float(np.asarray(frequency).ravel()[index[-1]])
        if per_frequency.all():
            where.append(f"at every frequency ({float(np.min(frequency)):.6g} Hz to "
                         f"{float(np.max(frequency)):.6g} Hz)" if per_frequency.size > 1
                         else f"at f = {f:.6g} Hz")
        else:
            hits = int(per_frequency.sum())
            where.append(f"at f = {f:.6g} Hz" + (f" (and {hits - 1} other frequencies)" if hits > 1 else ""))
        index = index[:-1]
    if index:
        where.append(f"in sample [{', '.join(str(int(i)) for i in index)}] of the batch")
    if where:
        message += " " + " ".join(where)
    if flat is not None and len(flat.unknown_names) == n:
        _u, _s, vh = np.linalg.svd(_equilibrated(stack[first:first + 1])[0])
        null = np.abs(vh[-1])
        involved = [flat.unknown_names[k] for k in np.flatnonzero(null > 0.1 * null.max())][:6]
        if involved:
            message += f": {', '.join(involved)} {'is' if len(involved) == 1 else 'are'} not determined"
    return f"{message}; {advice}"


def _worst_condition(matrices: np.ndarray, samples: int = 16) -> float:
    """Condition number of the row- and column-equilibrated matrices, on a spread sample.

    Equilibration removes the harmless spread of scales in MNA rows (conductances
    of 1e-5 S next to op-amp gains of 1e5); sampling at most ``samples`` matrices of
    the stack (first, last and evenly between) keeps the check cheap for
    frequency sweeps and Monte Carlo batches.
    """
    n = matrices.shape[-1]
    stack = matrices.reshape(-1, n, n)
    if stack.shape[0] == 0:
        return 0.0
    picked = stack[np.unique(np.linspace(0, stack.shape[0] - 1, min(samples, stack.shape[0])).astype(int))]
    return float(np.max(np.linalg.cond(_equilibrated(picked))))


def transfer_function_zpk(
    flat: FlatCircuit,
    node: str,
    *,
    reference: str | None = None,
    source: str | None = None,
    values: Mapping[str, Mapping[str, Any]] | None = None,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Numeric zeros, poles (rad/s) and gain of V(node)/source from the MNA pencil.

    Poles are the finite generalized eigenvalues of ``(-G, C)``; zeros those of
    the system pencil ``[[G, b], [c, 0]]`` against ``[[C, 0], [0, 0]]``; the gain
    matches the MNA solution at a test frequency.  ``values`` overrides
    per-element values by path (as :func:`circuitlab.analysis.mna.assemble`),
    e.g. the small-signal conductance of a diode.

    Parameters
    ----------
    flat
        A flattened circuit without a batch axis.
    node
        Output node.
    reference
        Reference node of the output (default ground).
    source
        Independent source driven with a unit AC value; default the AC values
        of the netlist's sources.
    values
        Per-element evaluated values by path, e.g. ``{"D1": {"conductance": g}}``.

    Returns
    -------
    tuple
        ``(zeros, poles, gain)``: zeros and poles in rad/s, real gain.
    """
    import scipy.linalg

    from circuitlab.analysis.mna import assemble, unit_excitation

    system = assemble(flat, values)
    if system.batch_shape:
        raise AnalysisError("transfer_function_zpk takes a single circuit, not a batch")
    b = _source_vector(system) if source is None else unit_excitation(flat, source)
    c = output_vector(flat, node, reference)
    G, C = system.G, system.C
    scale = _frequency_scale(G, C)
    poles = _polish_roots(G, C, _finite_eigenvalues(-G, C, scale), scale)
    n = G.shape[0]
    A = np.zeros((n + 1, n + 1), dtype=complex)
    B = np.zeros((n + 1, n + 1))
    A[:n, :n] = G
    A[:n, n] = -b
    A[n, :n] = c
    B[:n, :n] = C
    zeros = _polish_roots(A, B, _finite_eigenvalues(-A, B, scale), scale)
    s0 = 1j * scale * 0.7311
    response = c @ scipy.linalg.solve(G + s0 * C, b)
    shape = np.prod(s0 - zeros) / np.prod(s0 - poles)
    gain = response / shape
    if abs(gain.imag) > 1e-6 * abs(gain):
        warn_numerical("the transfer-function gain came out complex; pole/zero extraction is inaccurate")
    return _clean(zeros), _clean(poles), float(gain.real)


def _source_vector(system) -> np.ndarray:
    b = system.b_ac
    if not np.any(b):
        raise AnalysisError("the circuit has no AC source (give a source 'ac 1')", source=system.flat.circuit.source)
    return np.asarray(b, dtype=complex)


def _frequency_scale(G: np.ndarray, C: np.ndarray) -> float:
    """A characteristic angular frequency of the circuit (for thresholds)."""
    try:
        eigenvalues = np.abs(_finite_eigenvalues(-G, C, None))
    except np.linalg.LinAlgError:  # pragma: no cover
        return 1e3
    eigenvalues = eigenvalues[eigenvalues > 0]
    return float(np.exp(np.mean(np.log(eigenvalues)))) if eigenvalues.size else 1e3


def _polish_roots(M0: np.ndarray, M1: np.ndarray, roots: np.ndarray, scale: float,
                  iterations: int = 4) -> np.ndarray:
    """Newton-polish roots of det(M0 + s M1) = 0 (the QZ eigenvalues lose ~1e-6 on MNA pencils).

    The Newton step on the determinant is ``s -= 1 / trace((M0 + s M1)^-1 M1)``.  A
    polished root is kept only when it stays within 1e-3 (relative) of the
    eigenvalue it started from, so multiple or clustered roots are never moved to
    a neighbour; roots at the origin are left to :func:`_clean`.
    """
    polished = np.array(roots, dtype=complex)
    for index, start in enumerate(polished):
        if abs(start) < 1e-9 * scale:
            continue
        value = start
        try:
            for _ in range(iterations):
                trace = np.trace(np.linalg.solve(M0 + value * M1, M1))
                if not np.isfinite(trace) or trace == 0:
                    break
                step = 1.0 / trace
                value = value - step
                if abs(step) <= 1e-15 * abs(value):
                    break
        except np.linalg.LinAlgError:
            pass  # exactly singular: ``value`` is a root to working precision
        if np.isfinite(value) and abs(value - start) <= 1e-3 * abs(start):
            polished[index] = value
    return polished


def _finite_eigenvalues(A: np.ndarray, B: np.ndarray, scale: float | None) -> np.ndarray:
    import scipy.linalg

    values = scipy.linalg.eigvals(A, B)
    limit = 1e10 * (scale if scale else 1.0) if scale else 1e14
    finite = values[np.isfinite(values)]
    return finite[np.abs(finite) < limit]


def _clean(values: np.ndarray) -> np.ndarray:
    values = np.array(values, dtype=complex)
    magnitude = np.abs(values)
    values.real[np.abs(values.real) < 1e-9 * np.maximum(magnitude, 1e-300)] = 0.0
    values.imag[np.abs(values.imag) < 1e-9 * np.maximum(magnitude, 1e-300)] = 0.0
    tiny = magnitude < 1e-6
    values[tiny] = 0.0
    values = _conjugate_symmetric(values)
    order = np.lexsort((values.imag, np.abs(values)))
    return values[order]


def _conjugate_symmetric(values: np.ndarray) -> np.ndarray:
    """Make the complex roots of a real pencil exact conjugate pairs.

    The QZ eigenvalues and their Newton polish leave the two members of a pair
    conjugate only to ~1e-16 relative, which flips their order in
    ``np.sort_complex`` and makes ``control``/``scipy`` see a slightly complex
    polynomial.  Each root with a positive imaginary part is paired with the
    closest conjugate of a root with a negative one and both are replaced by
    their average; a root without a partner (a non-real pencil) is kept as is.
    """
    values = np.array(values, dtype=complex)
    upper = [int(i) for i in np.flatnonzero(values.imag > 0)]
    lower = [int(i) for i in np.flatnonzero(values.imag < 0)]
    for i in upper:
        if not lower:
            break
        distances = [abs(values[i] - np.conj(values[j])) for j in lower]
        best = int(np.argmin(distances))
        if distances[best] > 1e-6 * abs(values[i]):
            continue
        j = lower.pop(best)
        average = 0.5 * (values[i] + np.conj(values[j]))
        values[i], values[j] = average, np.conj(average)
    return values
