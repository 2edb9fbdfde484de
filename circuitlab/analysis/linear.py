"""Shared pieces of the linear analyses: circuit preparation, output selection, solves."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from circuitlab.analysis.csc import sorted_unique
from circuitlab.errors import AnalysisError, warn_numerical
from circuitlab.netlist import registry
from circuitlab.netlist.circuit import Circuit, FlatCircuit

__all__ = ["prepare", "output_vector", "solve_stacked", "singular_matrix_error", "NotFiniteResult",
           "ideal_opamp_circuit", "transfer_function_zpk"]

#: condition estimate above which a solve warns: cond * eps = 1e13 * 2.2e-16 ~ 2e-3 relative
#: error bound, so at most about three significant digits of the solution can be trusted
CONDITION_LIMIT = 1e13


class NotFiniteResult(AnalysisError):
    """A solve whose solution overflows floating point (refused: never printed as inf or nan)."""


def ideal_opamp_circuit(circuit: Circuit) -> Circuit:
    """A new circuit with every op-amp (in subcircuits too) made ideal (a nullor, ``level="ideal"``).

    Parameters
    ----------
    circuit
        The circuit, unchanged.
    """
    def convert(elements):
        return tuple(replace(e, level="ideal") if registry.is_opamp(e) else e for e in elements)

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
        Circuit, or a flat one (returned as is without ``values`` or ``ideal_opamps``).
    values
        Element path or ``.param`` substitutions (arrays give a batch axis).
    ideal_opamps
        Replace every op-amp by an ideal one first (:func:`ideal_opamp_circuit`).
    """
    if isinstance(circuit, FlatCircuit):
        if values or ideal_opamps:
            circuit = circuit.circuit
        else:
            return circuit
    from circuitlab.netlist.directives import Options, Temp, directive_cards

    if any(isinstance(card, (Temp, Options)) for card in directive_cards(circuit)):
        from circuitlab.analysis.directives import simulation_temperature

        simulation_temperature(circuit)  # a list of temperatures is refused even without diodes
    if ideal_opamps:
        circuit = ideal_opamp_circuit(circuit)
    return circuit.flatten(values)


def output_vector(flat: FlatCircuit, node: str, reference: str | None = None) -> np.ndarray:
    """Real selector ``c`` (length ``flat.size``) with ``c @ x = V(node) - V(reference)``.

    Parameters
    ----------
    flat, node, reference
        The flattened circuit (its unknowns ``x``), the output node, its reference (default ground).

    Raises
    ------
    circuitlab.errors.TopologyError, circuitlab.errors.AnalysisError
        For an unknown node; for an output that is identically zero (both nodes ground or equal).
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
        raise AnalysisError(f"output V({node}{', ' + reference if reference else ''}) is identically zero",
                            source=flat.circuit.source)
    return c


def solve_stacked(matrices: np.ndarray, rhs: np.ndarray, *, what: str,
                  flat: FlatCircuit | None = None, frequency: np.ndarray | None = None,
                  names: tuple[str, ...] | None = None) -> np.ndarray:
    """Solve a stack of small systems at once; singular or ill-conditioned ones are reported.

    Parameters
    ----------
    matrices
        Array of shape ``stack + (n, n)`` (real or complex), or one scipy.sparse matrix
        (the sparse path of large circuits: :func:`solve_sweep`).
    rhs, what
        Right-hand sides ``stack + (n,)`` (broadcast); the system's name for messages (``"AC"``).
    flat, frequency
        The circuit, if known (a singular matrix is then reported at its element, file and line,
        with the node or source loop it leaves undetermined); Hz of the last stack axis, if any.
    names
        Labels of the unknowns when they are not ``flat.unknown_names`` (a part of the circuit).

    Returns
    -------
    numpy.ndarray
        Solutions, shape ``stack + (n,)``.

    Raises
    ------
    circuitlab.errors.AnalysisError
        One line, for non-finite input, a singular matrix (the floating node or source loop;
        the frequency and sample) or a solution that overflows (the unknowns).  An ill-conditioned
        matrix (equilibrated 1-norm estimate above 1e13, on a sample of the stack for n <= 200)
        (or for one matrix up to :data:`EXACT_CONDITION_UP_TO`) emits a
        :class:`~circuitlab.errors.NumericalWarning`.
    """
    source = flat.circuit.source if flat is not None else None
    from circuitlab.analysis.sparse import Pencil, is_sparse

    if is_sparse(matrices):  # one sparse matrix (a DC system of the sparse path)
        return solve_sweep(Pencil(matrices), np.zeros(1), np.asarray(rhs)[None], what=what,
                           flat=flat)[0]
    if not (np.isfinite(matrices).all() and np.isfinite(rhs).all()):
        raise AnalysisError(f"the {what} matrix or its excitation has entries that are not finite "
                            "numbers: element values (or their products with the frequency) beyond "
                            "the floating-point range", source=source)
    try:
        with np.errstate(all="ignore"):
            solution = _solve(matrices, rhs)
    except np.linalg.LinAlgError:
        raise singular_matrix_error(matrices, what, flat, frequency=frequency, names=names) from None
    if not np.isfinite(solution).all():
        # a pivot that is tiny but not zero gives inf / nan instead of LinAlgError
        if _worst_condition(matrices) > 1 / np.finfo(float).eps:
            raise singular_matrix_error(matrices, what, flat, frequency=frequency, names=names)
        raise _overflow_error(solution, what, flat, names)
    # every small stack (sampled), and one matrix up to EXACT_CONDITION_UP_TO (a dense DC system)
    if matrices.shape[-1] <= 200 or (matrices.ndim == 2 and matrices.shape[-1] <= EXACT_CONDITION_UP_TO):
        worst = _worst_condition(matrices)
        if not np.isfinite(worst) or worst > CONDITION_LIMIT:
            warn_numerical(
                f"the {what} matrix is ill-conditioned (condition number about {worst:.3g} > "
                f"{CONDITION_LIMIT:.0e}): results may have lost most of their digits"
            )
    return solution


def _solve(matrices: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve the stack: batched dense LU for small systems, one sparse LU per matrix for large ones.

    A dense LU costs n^3 per matrix, where an MNA matrix of a few thousand unknowns has a few
    entries per row: above :data:`~circuitlab.analysis.lu.SPARSE_FROM` unknowns each
    matrix of the stack is factored as a sparse matrix (SuperLU) instead.
    """
    from circuitlab.analysis.lu import SPARSE_FROM, solve_dense_or_sparse

    n = matrices.shape[-1]
    if n < SPARSE_FROM:
        return np.linalg.solve(matrices, rhs[..., None])[..., 0]
    shape = np.broadcast_shapes(matrices.shape[:-2], rhs.shape[:-1])
    stack = np.broadcast_to(matrices, shape + (n, n)).reshape(-1, n, n)
    vectors = np.broadcast_to(rhs, shape + (n,)).reshape(-1, n)
    solution = np.empty(vectors.shape, dtype=np.result_type(stack.dtype, vectors.dtype))
    for index in range(stack.shape[0]):
        solution[index] = solve_dense_or_sparse(stack[index], vectors[index])
    return solution.reshape(shape + (n,))


def _overflow_error(solution: np.ndarray, what: str, flat: FlatCircuit | None,
                    names: tuple[str, ...] | None = None) -> NotFiniteResult:
    """One line naming the unknowns of a solution that are not finite (values overflow)."""
    n = solution.shape[-1]
    bad = np.flatnonzero(~np.isfinite(solution.reshape(-1, n)).all(axis=0))
    if names is not None:
        names = list(names)
    else:
        names = (list(flat.unknown_names) if flat is not None and len(flat.unknown_names) == n
                 else [f"unknown {k}" for k in range(n)])
    shown = ", ".join(names[k] for k in bad[:6]) + (f" and {bad.size - 6} more" if bad.size > 6 else "")
    location = {}
    if flat is not None:
        location = _location_of(flat, names[int(bad[0])])
    return NotFiniteResult(
        f"the {what} solution is not finite at {shown}: the result overflows floating point (about "
        "1.8e308); check for element values near the floating-point limits", **location)


def _location_of(flat: FlatCircuit, unknown: str) -> dict[str, Any]:
    """source / line / element of the element behind an unknown label (``v(a)``, ``i(V1)``)."""
    kind, _, rest = unknown.partition("(")
    name, internal, _ = rest[:-1].lower().partition("#")
    if internal:  # an internal node of an element (``v(D1#anode)``): the element itself
        kind = "i"
    chosen = None
    for element in flat.elements:
        if kind == "i" and element.path.lower() == name:
            chosen = element
            break
        if kind == "v" and any(node.lower() == name for node in element.nodes):
            chosen = element
            break
    if chosen is None:
        return {"source": flat.circuit.source}
    origin = chosen.origin
    return {"source": origin.source if origin else flat.circuit.source,
            "line": origin.line if origin else None, "element": chosen.path}


def _equilibrated(stack: np.ndarray) -> np.ndarray:
    """Row- then column-equilibrated copies of a stack of matrices (zero rows/columns kept)."""
    rows = np.abs(stack).max(axis=-1, keepdims=True)
    rows[rows == 0] = 1.0
    scaled = stack / rows
    columns = np.abs(scaled).max(axis=-2, keepdims=True)
    columns[columns == 0] = 1.0
    return scaled / columns


def singular_matrix_error(matrices: np.ndarray, what: str, flat: FlatCircuit | None, *,
                          frequency: np.ndarray | None = None,
                          names: tuple[str, ...] | list[str] | None = None) -> AnalysisError:
    """The one-line error for a singular (stack of) MNA matrices, located at the element concerned.

    The first singular matrix of the stack is found from its LU factors (a zero
    pivot; the most nearly singular one otherwise).  Its structure then says
    what is undetermined: a zero row or column names its unknown directly; else
    a rank-revealing QR factorization (column pivoting) of the equilibrated
    matrix gives a null vector, whose large entries are the unknowns left free.
    Node voltages left free are a floating node (or element values that cancel);
    branch currents left free are a loop of voltage sources, inductors or
    amplifier outputs.

    Parameters
    ----------
    matrices
        Array of shape ``stack + (n, n)``.
    what
        ``"DC"``, ``"AC"``: the system's name in the message.
    flat
        The circuit (names the unknowns, and locates the message), if known.
    frequency
        The frequencies of the last stack axis, if any.
    names
        Labels of the unknowns when they are not ``flat.unknown_names`` (the
        nonlinear system adds internal diode nodes).

    Returns
    -------
    circuitlab.errors.AnalysisError
    """
    from circuitlab.analysis.sparse import is_sparse

    n = matrices.shape[-1]
    if names is None and flat is not None and len(flat.unknown_names) == n:
        names = flat.unknown_names
    source = flat.circuit.source if flat is not None else None
    message = f"the {what} matrix is singular"
    if is_sparse(matrices):  # one matrix of the sparse path: never made dense
        if frequency is not None and np.size(frequency) == 1:
            message += f" at f = {float(np.ravel(frequency)[0]):.6g} Hz"
        return _explain(message, undetermined(matrices) if names is not None else [], names, flat, source)
    stack_shape = matrices.shape[:-2]
    stack = matrices.reshape(-1, n, n)
    if stack.shape[0] == 0 or n == 0:
        return AnalysisError(f"{message}: the circuit has no unknowns", source=source)
    singular = np.zeros(stack.shape[0], dtype=bool)
    for start in range(0, stack.shape[0], 4096):
        sign, _ = np.linalg.slogdet(_equilibrated(stack[start:start + 4096]))
        singular[start:start + 4096] = sign == 0
    if not singular.any():  # no zero pivot: the worst-conditioned one
        conditions = [_condition_estimate(m) for m in _equilibrated(stack)]
        singular[int(np.argmax(conditions))] = True
    first = int(np.flatnonzero(singular)[0])
    where = []
    index = np.unravel_index(first, stack_shape) if stack_shape else ()
    if frequency is not None and stack_shape and stack_shape[-1] == np.size(frequency):
        per_frequency = singular.reshape(-1, stack_shape[-1]).any(axis=0)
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
    return _explain(message, _undetermined(stack[first]) if names is not None else [], names, flat, source)


def _explain(message: str, free: list[int], names: Any, flat: FlatCircuit | None,
             source: str | None) -> AnalysisError:
    """The singular-matrix error from the indices of the unknowns left free."""
    advice = "check for floating nodes, loops of sources, or element values that cancel (negative resistors)"
    if names is None:
        return AnalysisError(f"{message}; {advice}", source=source)
    involved = [names[k] for k in free]
    nodes = [name[2:-1] for name in involved if name.startswith("v(")]
    currents = [name[2:-1] for name in involved if name.startswith("i(")]
    listed = lambda items: ", ".join(repr(item) for item in items[:6]) + (  # noqa: E731
        f" and {len(items) - 6} more" if len(items) > 6 else "")
    opamps = [c for c in currents if flat is not None and _is_opamp(flat, c)]
    if opamps:
        culprit = opamps[0]
        outputs = f" {listed(nodes)}" if nodes else ""
        text = (f"op-amp {culprit!r} has no working feedback: its inputs are fixed by the rest of the "
                f"circuit, so its output{outputs} is not determined; connect feedback from its output "
                "to its inverting input")
        location = _location_of(flat, f"i({culprit})")
    elif nodes:  # a free node voltage is the cause even when a source current moves with it
        text = (f"the voltage of node{'s' if len(nodes) > 1 else ''} {listed(nodes)} "
                f"{'is' if len(nodes) == 1 else 'are'} not determined: floating (nothing fixes "
                f"{'it' if len(nodes) == 1 else 'them'}), or element values cancel (a negative "
                "resistor across an equal positive one); add a resistor to ground or check the "
                "values around it")
        location = _location_of(flat, f"v({nodes[0]})") if flat is not None else {}
    elif currents:
        text = (f"the current{'s' if len(currents) > 1 else ''} of {listed(currents)} "
                f"{'is' if len(currents) == 1 else 'are'} not determined: a loop of voltage sources, "
                "inductors, controlled sources or amplifier outputs whose voltages depend on each "
                "other; break the loop with a series resistance")
        location = _location_of(flat, f"i({currents[0]})") if flat is not None else {}
    else:
        return AnalysisError(f"{message}; {advice}", source=source)
    location.setdefault("source", source)
    return AnalysisError(f"{message}: {text}", **location)


def _is_opamp(flat: FlatCircuit, path: str) -> bool:
    return any(element.path.lower() == path.lower() and registry.is_opamp(element.element)
               for element in flat.elements)


def _undetermined(matrix: np.ndarray) -> list[int]:
    """Indices of the unknowns a singular matrix leaves free (at most six are named).

    A zero column leaves its unknown free; a zero row is an equation with no
    terms (its unknown's node or branch is what is missing).  Otherwise the null
    vector of a column-pivoted QR factorization of the equilibrated matrix names
    the unknowns that can move together without changing any equation.
    """
    import scipy.linalg

    magnitude = np.abs(matrix)
    zero_columns = np.flatnonzero(~magnitude.any(axis=0))
    if zero_columns.size:
        return [int(k) for k in zero_columns]
    zero_rows = np.flatnonzero(~magnitude.any(axis=1))
    if zero_rows.size:
        return [int(k) for k in zero_rows]
    scaled = _equilibrated(matrix[None])[0]
    try:
        _q, r, pivots = scipy.linalg.qr(scaled, pivoting=True, check_finite=False)
    except (np.linalg.LinAlgError, ValueError):
        return []
    diagonal = np.abs(np.diag(r))
    n = matrix.shape[-1]
    rank = int(np.count_nonzero(diagonal > 1e3 * n * np.finfo(float).eps * max(diagonal[0], 1e-300)))
    rank = min(rank, n - 1)
    null = np.zeros(n, dtype=r.dtype)
    null[rank] = 1.0
    if rank:
        null[:rank] = scipy.linalg.solve_triangular(r[:rank, :rank], -r[:rank, rank], check_finite=False)
    vector = np.zeros(n)
    vector[pivots] = np.abs(null)
    if not np.isfinite(vector).all() or vector.max() == 0:
        return [int(pivots[rank])]
    return [int(k) for k in np.flatnonzero(vector > 0.1 * vector.max())]


def _condition_estimate(matrix: np.ndarray) -> float:
    """LAPACK's 1-norm condition estimate (``gecon`` on the LU factors) of one matrix.

    Costs one LU factorization, like the solve itself, where a condition number
    from the SVD costs several times more (and fails to converge on some
    matrices); ``inf`` for an exactly singular matrix.
    """
    import warnings

    import scipy.linalg
    from scipy.linalg import lapack

    if matrix.size == 0:
        return 0.0
    norm = float(np.abs(matrix).sum(axis=0).max())
    if norm == 0:
        return np.inf
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # LinAlgWarning for an exactly singular matrix
        lu, _pivots = scipy.linalg.lu_factor(matrix, check_finite=False)
    gecon = lapack.zgecon if np.iscomplexobj(lu) else lapack.dgecon
    rcond, info = gecon(lu, norm, norm="1")
    if info != 0 or not rcond > 0:
        return np.inf
    return float(1.0 / rcond)


#: up to this size the condition number is computed exactly (an inverse costs what an LU does)
EXACT_CONDITION_UP_TO = 1000


def _worst_condition(matrices: np.ndarray, samples: int = 16) -> float:
    """1-norm condition estimate of the row- and column-equilibrated matrices, on a spread sample.

    Equilibration removes the harmless spread of scales in MNA rows (conductances
    of 1e-5 S next to op-amp gains of 1e5); sampling at most ``samples`` matrices of
    the stack (first, last and evenly between) keeps the check cheap for
    frequency sweeps and Monte Carlo batches.
    """
    n = matrices.shape[-1]
    stack = matrices.reshape(-1, n, n)
    if stack.shape[0] == 0:
        return 0.0
    if not np.isfinite(stack).all():
        return np.inf
    picked = stack[sorted_unique(np.linspace(0, stack.shape[0] - 1, min(samples, stack.shape[0])).astype(int))]
    if n <= EXACT_CONDITION_UP_TO:
        # the exact 1-norm condition number through numpy's inverse: no scipy.linalg import (about
        # 0.3 s of a short command's start-up) for the small systems every solve checks
        with np.errstate(all="ignore"):
            conditions = np.linalg.cond(_equilibrated(picked), 1)
        return float(np.max(np.where(np.isnan(conditions), np.inf, conditions)))
    return max(_condition_estimate(matrix) for matrix in _equilibrated(picked))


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
    b = _source_vector(system) if source is None else system.pad(unit_excitation(flat, source))
    c = system.pad(output_vector(flat, node, reference))  # zero at devices' internal nodes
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
    try:
        response = c @ scipy.linalg.solve(G + s0 * C, b)
    except np.linalg.LinAlgError:  # the matrix is singular at every s: a floating node or a loop
        raise singular_matrix_error(G + s0 * C, "AC", flat) from None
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


# ------------------------------------------------- the sparse path (large circuits)
def solve_sweep(pencil: Any, s_values: np.ndarray, rhs: np.ndarray, *, what: str,
                flat: Any = None, frequency: np.ndarray | None = None, trans: str = "N") -> np.ndarray:
    """``x_k = (G + s_k C)^-1 rhs_k`` for every ``s_k``: refactorizations on one pivot order.

    All matrices are refactored on the pivots and fill pattern of the first in one compiled
    call (:func:`circuitlab.analysis.sparse.sweep`); those whose pivots fail the growth
    check get a fresh SuperLU factorization.  The sparse counterpart of
    :func:`circuitlab.analysis.linear.solve_stacked`, with the
    same refusals: entries that are not finite, a singular matrix (located as there),
    a solution that overflows; and the same warning for an ill-conditioned matrix
    (:func:`condition_estimate` on at most 16 matrices spread over the sweep).

    Parameters
    ----------
    pencil
        The matrices' pattern and data.
    s_values
        Complex frequencies ``s`` (``0`` for DC), shape ``(k,)``.
    rhs
        Right-hand sides, shape ``(n,)`` or ``(k, n)``.
    what, flat, frequency
        As for :func:`~circuitlab.analysis.linear.solve_stacked` (``frequency`` in Hz, one per ``s``).
    trans
        ``"T"`` solves the transposed systems (the adjoint of a noise analysis) with the same
        factors.

    Returns
    -------
    numpy.ndarray
        Solutions, shape ``(k, n)``.
    """
    from circuitlab.analysis import sparse
    from circuitlab.errors import warn_numerical

    s_values = np.atleast_1d(np.asarray(s_values))
    count, n = s_values.size, pencil.size
    rhs = np.asarray(rhs)
    rows = rhs.reshape(-1, n) if rhs.ndim == 2 and rhs.shape[0] == count else rhs.reshape(1, n)
    rhs = np.broadcast_to(rhs, (count, n))
    source = flat.circuit.source if flat is not None else None
    if not (np.isfinite(pencil.g_data).all() and np.isfinite(pencil.c_data).all()
            and np.isfinite(rhs).all() and np.isfinite(s_values).all()
            and np.isfinite(np.abs(s_values).max(initial=0.0) * np.abs(pencil.c_data).max(initial=0.0))):
        raise AnalysisError(f"the {what} matrix or its excitation has entries that are not finite "
                            "numbers: element values (or their products with the frequency) beyond "
                            "the floating-point range", source=source)
    complex_result = np.iscomplexobj(s_values) or np.iscomplexobj(rhs)
    checked = np.zeros(count, dtype=bool)
    checked[np.linspace(0, count - 1, min(16, count)).astype(int)] = True
    worst = 0.0
    # every matrix refactored on the pivots of the first (one compiled call); the ones whose
    # pivots do not hold, or whose solution is not finite, are factored afresh below
    swept = sparse.sweep(pencil, s_values, rows, checked, trans=trans) if count else None
    if swept is None:
        solution = np.empty((count, n), dtype=complex if complex_result else float)
        pending = np.arange(count)
    else:
        solution, status, conditions = swept
        pending = np.flatnonzero((status != 0) | ~np.isfinite(solution).all(axis=1))
        done = checked & (status == 0)
        if done.any():
            worst = float(np.max(conditions[done]))
    for k in pending:
        matrix = pencil.matrix(s_values[k])
        at = None if frequency is None else np.atleast_1d(frequency)[k:k + 1]
        try:
            factors = sparse.factor(matrix, pencil.key, reuse_pivots=False)
        except np.linalg.LinAlgError:
            raise singular_matrix_error(matrix, what, flat, frequency=at) from None
        with np.errstate(all="ignore"):
            x = factors.solve(np.asarray(rhs[k]), trans=trans)
        if not np.isfinite(x).all():
            if sparse.condition_estimate(factors) > 1 / np.finfo(float).eps:
                raise singular_matrix_error(matrix, what, flat, frequency=at)
            raise _overflow_error(x[None], what, flat)
        if checked[k]:
            worst = max(worst, sparse.condition_estimate(factors))
        solution[k] = x
    if not math.isfinite(worst) or worst > CONDITION_LIMIT:
        warn_numerical(
            f"the {what} matrix is ill-conditioned (condition number about {worst:.3g} > "
            f"{CONDITION_LIMIT:.0e}): results may have lost most of their digits")
    return solution


def undetermined(matrix: Any, dense_limit: int = 2000) -> list[int]:
    """Indices of the unknowns a singular sparse matrix leaves free (empty when not found).

    A zero column or row names its unknown directly.  Otherwise the matrix splits into
    the blocks of the connected components of its pattern (a floating part of the
    circuit is a block of its own at DC); the first singular block of at most
    ``dense_limit`` unknowns is examined densely by
    :func:`circuitlab.analysis.linear._undetermined`.  Nothing larger is made dense.
    """
    import scipy.sparse
    from scipy.sparse.csgraph import connected_components

    if hasattr(matrix, "to_scipy"):  # a CscMatrix of the sparse path
        matrix = matrix.to_scipy()
    matrix = matrix.tocsc()
    magnitude = abs(matrix)
    column_sums = np.asarray(magnitude.sum(axis=0)).ravel()
    zero = np.flatnonzero(column_sums == 0)
    if zero.size:
        return [int(k) for k in zero[:6]]
    row_sums = np.asarray(magnitude.sum(axis=1)).ravel()
    zero = np.flatnonzero(row_sums == 0)
    if zero.size:
        return [int(k) for k in zero[:6]]
    pattern = scipy.sparse.csr_matrix((np.ones(matrix.nnz), matrix.indices, matrix.indptr),
                                      shape=matrix.shape).T
    count, labels = connected_components(pattern, directed=False)
    sizes = np.bincount(labels, minlength=count)
    for label in np.argsort(sizes, kind="stable"):
        if sizes[label] > dense_limit:
            break
        members = np.flatnonzero(labels == label)
        block = matrix[members][:, members].toarray()
        if count > 1:
            try:
                import scipy.sparse.linalg

                scipy.sparse.linalg.splu(scipy.sparse.csc_matrix(block))
                continue  # regular block
            except RuntimeError:
                pass
        return [int(members[k]) for k in _undetermined(block)]
    return []
