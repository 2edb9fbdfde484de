"""DC operating points and small-signal values of a whole batch at once (Monte Carlo, E-series search).

The small-signal model of a circuit with nonlinear devices (diodes, swing-limited TL074 op-amps,
any module of :mod:`circuitlab.devices`) depends on each sample's own bias.  Solving one
operating point per sample (:func:`circuitlab.analysis.small_signal.linearize_batch`) costs
milliseconds a sample; here the DC equations ``G x = b + N c(K x)`` of the
:class:`~circuitlab.analysis.nonlinear.NonlinearSystem` are written as affine functions of the
toleranced values (every R, C, L, controlled-source gain and source value enters ``G`` or ``b``
through an affine stamp, checked at three values of each before use), and Newton-Raphson runs
on the sample axis: all samples iterate together as stacked numpy solves with the Jacobian
``G - N J K`` of each sample (``J`` block-diagonal by device, each block a device's full
``dc/du``), each sample stops when it has converged (a mask), and every device limits its own
controls (SPICE ``pnjlim`` for junctions).  Every device is evaluated over the sample axis with
its module's own ``evaluate``/``limit`` (:mod:`.device_batch`, compiled by numba).  Samples that
do not converge in :data:`MAX_ITERATIONS` are solved one by one with every convergence aid of
:func:`circuitlab.analysis.nonlinear.solve_dc`.  The linearization then calls each device
module's ``small_signal`` hook on each sample's Jacobian blocks, as
:func:`circuitlab.analysis.small_signal.linearize` does for one circuit.

:func:`nominal_is_exact` tells, cheaply and in batch, which samples keep the nominal
linearization exactly (small-signal values equal to the nominal path's to :data:`EXACT_RTOL`):
``bias="auto"`` of :func:`~circuitlab.tolerance.montecarlo.monte_carlo` solves only the others.
First an a-priori proof without any solve (:class:`ExactnessBound`): the residual of the affine
DC model at the nominal operating point is a product of the factors with precomputed matrices,
and where every device's Jacobian is bounded around that point (:data:`JACOBIAN_RANGES`: an
op-amp's input-stage slope and clamp, a diode's conductance and capacitance), a contraction
argument bounds how far the sample's operating point can be, and shows its small-signal values
stay the nominal path's.  The samples it cannot decide get two batched Newton steps from the
nominal operating point, whose small-signal values must both equal the nominal path's.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import field
from typing import Any

import numpy as np

from circuitlab.data_classes import dataclass
from circuitlab.tolerance.device_batch import evaluate_samples, limit_samples

__all__ = ["BiasModel", "bias_model", "solve_bias", "small_signal_values", "nominal_is_exact",
           "ExactnessBound", "exactness_bound", "JACOBIAN_RANGES", "MAX_ITERATIONS", "EXACT_RTOL", "NotAffine"]

#: Newton iterations of the batched solve before a sample goes to the one-by-one solver
MAX_ITERATIONS = 60
#: convergence of the batched Newton: SPICE's test (reltol, vntol), then POLISH more iterations,
#: so that the small-signal values (a diode's conductance is exponential in its voltage) keep
#: the digits Newton's quadratic convergence gives rather than the test's six
RELTOL = 1e-6
VNTOL = 1e-9
POLISH = 2
#: the stamps of a toleranced value must be affine in it to this (relative) to be used here
AFFINE_RTOL = 1e-12
#: a sample keeps the nominal linearization when each of its small-signal values (an op-amp's
#: effective A0 and GBW, i.e. its input-stage slope and inactive clamp; a diode's conductance
#: and capacitance) equals the nominal path's to this (relative), at both of two Newton
#: iterates from the nominal operating point
EXACT_RTOL = 1e-12


class NotAffine(Exception):
    """The DC equations are not affine in a toleranced value (the caller solves per sample)."""


def _sample_system(circuit: Any, resolved: Any, factors: np.ndarray) -> Any:
    """The nonlinear system of one sample (``factors`` of shape ``(k,)``)."""
    from circuitlab.analysis.nonlinear import build_system
    from circuitlab.analysis.small_signal import batch_sample

    flat = circuit.flatten(resolved.values(np.asarray(factors, dtype=float)[None]))
    return build_system(batch_sample(flat, (0,)))


def _dc_rhs(system: Any) -> np.ndarray:
    from circuitlab.analysis.nonlinear import dc_waveforms, source_values

    return system.rhs(source_values(system, waveforms=dc_waveforms(system)))


@dataclass(frozen=True)
class BiasModel:
    """The DC equations ``G(x) u = b(x) + N c(K u)`` of a circuit, affine in the toleranced values.

    Attributes
    ----------
    system
        The nominal :class:`~circuitlab.analysis.nonlinear.NonlinearSystem`.
    G0, b0
        Nominal matrix ``(n, n)`` and DC right-hand side ``(n,)``.
    dG, db
        Change of ``G`` and ``b`` per unit of each variable, ``(k, n, n)`` and ``(k, n)``.
    inverse
        Per toleranced column: the variable is ``1 / factor`` (resistors: a conductance).
    incidence
        ``K``, ``(P, n)``.
    nominal_solution
        The nominal operating point (the batched Newton's starting point).
    circuit, resolved
        For the samples solved one by one.
    bounds
        The :class:`ExactnessBound` of each set of nominal values, built on first need.
    """

    system: Any
    G0: np.ndarray
    b0: np.ndarray
    dG: np.ndarray
    db: np.ndarray
    inverse: np.ndarray
    incidence: np.ndarray
    nominal_solution: np.ndarray
    circuit: Any
    resolved: Any
    bounds: dict = field(default_factory=dict, compare=False, repr=False)

    def variables(self, factors: np.ndarray) -> np.ndarray:
        """``x - 1`` per sample and column, ``(m, k)``."""
        factors = np.asarray(factors, dtype=float)
        return np.where(self.inverse, 1.0 / factors, factors) - 1.0

    def matrices(self, factors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``G`` ``(m, n, n)`` and ``b`` ``(m, n)`` of every sample."""
        delta = self.variables(factors)
        G = self.G0 + np.einsum("mk,kij->mij", delta, self.dG)
        b = self.b0 + delta @ self.db
        return G, b


def bias_model(circuit: Any, resolved: Any) -> BiasModel:
    """The affine DC model of ``circuit`` over the columns of ``resolved``.

    Parameters
    ----------
    circuit
        The nominal :class:`~circuitlab.netlist.circuit.Circuit`.
    resolved
        Its :class:`~circuitlab.tolerance.sampling.ResolvedTolerances`.

    Returns
    -------
    BiasModel

    Raises
    ------
    NotAffine
        A toleranced value changes a device's parameters or connections (an op-amp's A0,
        a diode's IS), or enters the stamps non-affinely (a ``.param`` used in a product).
    """
    from circuitlab.analysis.nonlinear import solve_dc

    k = resolved.size
    system = _sample_system(circuit, resolved, np.ones(k))
    G0, b0 = system.G, _dc_rhs(system)
    inverse = np.array([letter == "R" for letter in resolved.letters], dtype=bool)
    dG = np.zeros((k,) + G0.shape)
    db = np.zeros((k,) + b0.shape)
    for j in range(k):
        systems = []
        for x in (2.0, 3.0):
            factors = np.ones(k)
            factors[j] = 1.0 / x if inverse[j] else x
            systems.append(_sample_system(circuit, resolved, factors))
        for other in systems:
            if not _same_devices(other, system):
                raise NotAffine(f"{resolved.paths[j]} changes a nonlinear device or its connections")
        g2, g3 = systems[0].G - G0, systems[1].G - G0
        r2, r3 = _dc_rhs(systems[0]) - b0, _dc_rhs(systems[1]) - b0
        # entry by entry, against the entries themselves: a change added to a large entry rounds there
        scale_g = np.abs(G0) + np.abs(systems[1].G)
        scale_b = np.abs(b0) + np.abs(b0 + r3)
        if (np.any(np.abs(g3 - 2 * g2) > AFFINE_RTOL * scale_g + 4 * np.finfo(float).eps * scale_g)
                or np.any(np.abs(r3 - 2 * r2) > AFFINE_RTOL * scale_b + 4 * np.finfo(float).eps * scale_b)):
            raise NotAffine(f"{resolved.paths[j]} does not enter the DC equations affinely")
        dG[j], db[j] = g2, r2
    x0, _ = solve_dc(system, b0, where="nominal operating point of the batch")
    return BiasModel(system, G0, b0, dG, db, inverse, system.incidence(), x0, circuit, resolved)


def _same_devices(other: Any, system: Any) -> bool:
    """Whether two systems place the same devices with the same parameters at the same unknowns."""
    return (other.size == system.size and np.array_equal(other.injection, system.injection)
            and np.array_equal(other.parameters, system.parameters)
            and np.array_equal(other.kinds, system.kinds)
            and np.array_equal(other.plus, system.plus) and np.array_equal(other.minus, system.minus)
            and np.array_equal(other.control_offsets, system.control_offsets)
            and np.array_equal(other.output_offsets, system.output_offsets))


def _evaluate(model: BiasModel, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(c, dc/du, dq/du)`` of every sample: ``(m, O)``, ``(m, O, P)`` (block-diagonal by device)."""
    system = model.system
    m = u.shape[0]
    c = np.zeros((m, system.port_count))
    g = np.zeros((m, system.port_count, system.control_count))
    cq = np.zeros_like(g)
    for d, device in enumerate(system.devices):
        c0, c1 = system.control_offsets[d], system.control_offsets[d + 1]
        o0, o1 = system.output_offsets[d], system.output_offsets[d + 1]
        c[:, o0:o1], g[:, o0:o1, c0:c1], cq[:, o0:o1, c0:c1] = evaluate_samples(
            device.module, u[:, c0:c1], system.parameters[d])
    return c, g, cq


def _limit(model: BiasModel, new: np.ndarray, old: np.ndarray) -> np.ndarray:
    """Every device's own limiting of each sample's Newton update of its controls."""
    system = model.system
    limited = np.array(new, dtype=float)
    for d, device in enumerate(system.devices):
        c0, c1 = system.control_offsets[d], system.control_offsets[d + 1]
        limited[:, c0:c1] = limit_samples(device.module, new[:, c0:c1], old[:, c0:c1], system.parameters[d])
    return limited


def _step(model: BiasModel, G: np.ndarray, b: np.ndarray, u: np.ndarray,
          c: np.ndarray, g: np.ndarray) -> np.ndarray:
    """The Newton iterate ``(G - N J K)^-1 (b + N (c - J u))`` of every sample (NaN where singular)."""
    N, K = model.system.injection, model.incidence
    jacobian = G - (N @ g) @ K  # stacked matrix products: (n, O) (m, O, P) (P, n)
    rhs = b + (c - (g @ u[..., None])[..., 0]) @ N.T
    with np.errstate(all="ignore"):
        try:
            return np.linalg.solve(jacobian, rhs[..., None])[..., 0]
        except np.linalg.LinAlgError:
            pass
        out = np.full(rhs.shape, np.nan)  # a singular sample: the others still get their step
        for i in range(rhs.shape[0]):
            try:
                out[i] = np.linalg.solve(jacobian[i], rhs[i])
            except np.linalg.LinAlgError:
                continue
        return out


def solve_bias(model: BiasModel, factors: np.ndarray) -> np.ndarray:
    """Operating point of every sample, ``(m, n)``: batched Newton, stragglers one by one.

    Parameters
    ----------
    model
        From :func:`bias_model`.
    factors
        ``value / nominal`` per sample and toleranced column, ``(m, k)``.

    Returns
    -------
    numpy.ndarray
        The unknowns of every sample (node voltages, branch currents, internal nodes).
    """
    factors = np.asarray(factors, dtype=float)
    m = factors.shape[0]
    G, b = model.matrices(factors)
    x = np.broadcast_to(model.nominal_solution, (m, model.system.size)).copy()
    remaining = np.full(m, -1)  # iterations left after the convergence test passed (-1: not yet)
    converged = np.zeros(m, dtype=bool)
    x = _newton(model, G, b, x, remaining, converged, MAX_ITERATIONS)
    stragglers = np.flatnonzero(~converged | ~np.all(np.isfinite(x), axis=1))
    if stragglers.size:
        for i in stragglers:
            x[i] = _solve_one(model, factors[i])
        remaining = np.full(stragglers.size, POLISH)
        x[stragglers] = _newton(model, G[stragglers], b[stragglers], x[stragglers], remaining,
                                np.ones(stragglers.size, dtype=bool), POLISH)
    return x


def _newton(model: BiasModel, G: np.ndarray, b: np.ndarray, x: np.ndarray, remaining: np.ndarray,
            converged: np.ndarray, iterations: int) -> np.ndarray:
    """Newton on the samples still iterating; ``remaining`` and ``converged`` are updated in place."""
    K = model.incidence
    u_used = x @ K.T
    for _iteration in range(iterations):
        rows = np.flatnonzero(remaining != 0)
        if rows.size == 0:
            break
        u = _limit(model, x[rows] @ K.T, u_used[rows])
        c, g, _ = _evaluate(model, u)
        new = _step(model, G[rows], b[rows], u, c, g)
        finite = np.all(np.isfinite(new), axis=1)
        change = np.abs(new - x[rows])
        passed = finite & np.all(change <= RELTOL * np.maximum(np.abs(new), np.abs(x[rows])) + VNTOL, axis=1)
        # a sample whose step is not finite stops here and goes to the one-by-one solver
        x[rows] = np.where(finite[:, None], new, x[rows])
        remaining[rows[~finite]] = 0
        u_used[rows] = u
        counting = remaining[rows] > 0
        remaining[rows[counting]] -= 1
        start = rows[passed & ~counting]
        converged[start] = True
        remaining[start] = POLISH
    return x


def _solve_one(model: BiasModel, factors: np.ndarray) -> np.ndarray:
    """One sample with every convergence aid (the per-sample path), warm-started at nominal."""
    from circuitlab.analysis.nonlinear import solve_dc

    system = _sample_system(model.circuit, model.resolved, factors)
    x, _ = solve_dc(system, _dc_rhs(system), initial=model.nominal_solution,
                    where="operating point of a batch sample")
    return x


def _device_values(system: Any, d: int, block_g: np.ndarray, block_cq: np.ndarray) -> dict[str, np.ndarray]:
    """Device ``d``'s ``small_signal`` values (or its Jacobian blocks) of every sample, ``(m,)`` arrays.

    ``block_g``, ``block_cq``: its Jacobian blocks ``(m, outputs, controls)``.
    """
    device = system.devices[d]
    m, outputs, controls = block_g.shape
    hook = getattr(device.module, "small_signal", None)
    fields: dict[str, np.ndarray] = {}
    if hook is None:  # the Jacobian blocks themselves, as small_signal.linearize gives them
        for k in range(outputs):
            for j in range(controls):
                fields[f"g{k}_{j}"] = np.array(block_g[:, k, j])
        for k in range(outputs):
            for j in range(controls):
                fields[f"cq{k}_{j}"] = np.array(block_cq[:, k, j])
        return fields
    # the hook once per distinct pair of blocks (a batch whose bias does not move has one)
    blocks = np.concatenate([block_g.reshape(m, -1), block_cq.reshape(m, -1)], axis=1)
    if m and np.array_equal(blocks, np.broadcast_to(blocks[0], blocks.shape)):
        distinct, inverse = blocks[:1], np.zeros(m, dtype=np.intp)
    else:
        distinct, inverse = np.unique(blocks, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
    size = outputs * controls
    for row, pair in enumerate(distinct):
        values = hook(pair[:size].reshape(outputs, controls), pair[size:].reshape(outputs, controls),
                      system.parameters[d])
        for name, value in values.items():
            fields.setdefault(name, np.empty(distinct.shape[0]))[row] = value
    return {name: column[inverse] for name, column in fields.items()}


def _linearization(model: BiasModel, g: np.ndarray, cq: np.ndarray) -> dict[str, dict[str, np.ndarray]]:
    """Each device's ``small_signal`` values (or its Jacobian blocks) of every sample, ``(m,)`` arrays."""
    system = model.system
    result: dict[str, dict[str, np.ndarray]] = {}
    for d, device in enumerate(system.devices):
        c0, c1 = system.control_offsets[d], system.control_offsets[d + 1]
        o0, o1 = system.output_offsets[d], system.output_offsets[d + 1]
        result[device.element.lower()] = _device_values(system, d, g[:, o0:o1, c0:c1], cq[:, o0:o1, c0:c1])
    return result


def _keeps(fields: Mapping[str, np.ndarray], reference: Mapping[str, float], m: int) -> np.ndarray:
    """Which of ``m`` samples have every value of ``fields`` equal to ``reference``'s to :data:`EXACT_RTOL`."""
    passed = np.ones(m, dtype=bool)
    for name, own in fields.items():
        value = reference.get(name)
        if value is None:  # a value the nominal path does not have: not the nominal path's model
            return np.zeros(m, dtype=bool)
        value = np.asarray(value, dtype=float)
        passed &= np.abs(own - value) <= EXACT_RTOL * np.abs(value)
    return passed


def small_signal_values(model: BiasModel, factors: np.ndarray) -> dict[str, dict[str, np.ndarray]]:
    """``{path (lower case): {name: (m,) array}}`` per sample, as :func:`~circuitlab.analysis.small_signal.linearize`.

    Parameters
    ----------
    model, factors
        From :func:`bias_model`; the ``(m, k)`` factors of the samples.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> from circuitlab.tolerance.sampling import as_tolerance_set
    >>> diode = Circuit.from_spice("d\\nV1 in 0 dc 5\\nR1 in a 1k\\nD1 a 0 D1N4148\\n")
    >>> model = bias_model(diode, as_tolerance_set({"R1": "1%"}).resolve(diode))
    >>> g = small_signal_values(model, np.array([[1.0], [2.0]]))["d1"]["conductance"]
    >>> round(float(g[0] / g[1]), 1)  # 2 R1: about half the current, so half of g = I / (n Vt)
    1.9
    """
    x = solve_bias(model, factors)
    _c, g, cq = _evaluate(model, x @ model.incidence.T)
    return _linearization(model, g, cq)


# ------------------------------------------------------------------ the a-priori test
#: the a-priori test proves a sample only when the contraction factor of its simplified Newton map
#: is at most this, and the devices' part of it at most DEVICE_CONTRACTION (then Newton from the
#: nominal operating point converges at least linearly, by half an error at every step)
CONTRACTION = 0.5
DEVICE_CONTRACTION = 0.25
#: draws (seed 0) of the tolerances that shape the a-priori test's ball (:func:`exactness_bound`)
REFERENCE_SAMPLES = 1024
#: a junction's box stays in ``[JUNCTION_FLOOR, vcrit]``: SPICE's pnjlim leaves every step there alone
JUNCTION_FLOOR = -0.25


def _evaluate_points(module: Any, u: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(c, dc/du, dq/du)`` of one device at a few control points, in plain Python.

    The same module function :func:`.device_batch.evaluate_samples` compiles: a handful of points
    is not worth the compilation (a batch the a-priori test proves needs none).
    """
    u = np.asarray(u, dtype=float)
    m, nc = u.shape
    no = len(module.OUTPUTS)
    c, q = np.zeros((m, no)), np.zeros((m, no))
    g, cq = np.zeros((m, no, nc)), np.zeros((m, no, nc))
    for i in range(m):
        module.evaluate(u[i], p, c[i], g[i], q[i], cq[i])
    return c, g, cq


def _opamp_ranges(module: Any, lo: np.ndarray, hi: np.ndarray,
                  p: np.ndarray) -> tuple[np.ndarray, ...] | None:
    """Jacobian ranges of a limited op-amp over the controls ``[lo, hi]`` (``vd``, ``V(out)``).

    Its input-stage slope ``gm(vd)`` (``1 - tanh²``) is even and falls with ``|vd|``: the range is
    ``gm`` at the largest and at the smallest ``|vd|`` of the box.  Its clamp conductance depends on
    ``V(out)`` alone, zero inside the swing and one constant beyond it: ``[0, largest of both ends]``.
    No cross terms, no charges (checked).
    """
    a_max = max(abs(lo[0]), abs(hi[0]))
    a_min = 0.0 if lo[0] <= 0.0 <= hi[0] else min(abs(lo[0]), abs(hi[0]))
    _c, g, cq = _evaluate_points(module, np.array([[a_max, lo[1]], [a_min, hi[1]]]), p)
    if g.shape[1:] != (2, 2) or np.any(g[:, 0, 1]) or np.any(g[:, 1, 0]) or np.any(cq):
        return None
    g_lo, g_hi = np.zeros((2, 2)), np.zeros((2, 2))
    g_lo[0, 0], g_hi[0, 0] = g[0, 0, 0], g[1, 0, 0]
    g_hi[1, 1] = max(g[0, 1, 1], g[1, 1, 1])
    return g_lo, g_hi, np.zeros((2, 2)), np.zeros((2, 2))


def _diode_ranges(module: Any, lo: np.ndarray, hi: np.ndarray,
                  p: np.ndarray) -> tuple[np.ndarray, ...] | None:
    """Jacobian ranges of a junction diode over ``[lo, hi]``: its values at both ends.

    Above ``-BV`` the conductance (the reverse law, then from ``-3 vte`` the forward exponential
    and its linear continuation) and the capacitance (diffusion ``TT g`` plus the depletion law
    and its linear extension above ``FC VJ``) never fall with the junction voltage.  The box must
    stay in ``[max(JUNCTION_FLOOR, breakdown limit), vcrit]``, where the diode's ``limit``
    (pnjlim) changes no Newton step: else None.
    """
    vte, breakdown, vcrit = p[module.P_VTE], p[module.P_BV], p[module.P_VCRIT]
    floor = JUNCTION_FLOOR
    if breakdown < 1e300:  # the diode's limit mirrors pnjlim below min(0, -bv + 10 vte)
        floor = max(floor, min(0.0, -breakdown + 10.0 * vte))
    if not (lo[0] >= floor and hi[0] <= vcrit):
        return None
    _c, g, cq = _evaluate_points(module, np.array([[lo[0]], [hi[0]]]), p)
    return g[0], g[1], cq[0], cq[1]


#: device module -> the ranges of its Jacobian blocks ``dc/du`` and ``dq/du`` over a box of its
#: controls, ``(g_lo, g_hi, cq_lo, cq_hi)``, or None where the module's bound does not hold; its
#: ``small_signal`` hook is monotone in each Jacobian entry (so the corners bound its values)
JACOBIAN_RANGES = {"circuitlab.devices.opamp": _opamp_ranges, "circuitlab.devices.diode": _diode_ranges}


@dataclass(frozen=True)
class ExactnessBound:
    """An a-priori proof that a sample keeps the nominal linearization, without a solve.

    With ``A = G0 - N J0 K`` the Jacobian at the nominal operating point ``x0`` and ``X`` its
    computed inverse, a sample's DC equations ``F(x) = G x - b - N c(K x) = 0`` (``G = G0 + E``,
    ``E = Σ_j δ_j dG_j``, :class:`BiasModel`) have the simplified Newton map
    ``T(x) = x - X F(x)``.  Take the box ``B = {|x - x0| <= w}`` (``w`` = :attr:`weights`; the
    norm ``||y||_w = max |y_i| / w_i``).  In ``B`` every device's Jacobian stays in a range
    ``[J_lo, J_hi]`` (:data:`JACOBIAN_RANGES`; ``Γ = J_hi - J_lo``) and every device the output
    depends on has small-signal values equal to the nominal path's to :data:`EXACT_RTOL` (at all
    corners of its range).  Entry by entry ``|I - X J(x)| <= |I - X A| + Σ_j |δ_j| |X dG_j| +
    |X N| Γ |K|``, so ``T`` is Lipschitz on ``B`` with ``κ`` = the ``w``-norm of that sum, and it
    moves ``x0`` by ``η = ||X F(x0)||_w`` (the affine residual: a product with the factors, no
    solve).  A sample with ``κ <=`` :data:`CONTRACTION` and ``η <= (1 - κ) / 2`` has exactly one
    operating point ``x*`` in ``B``, within ``η / (1 - κ)`` of ``x0`` (contraction mapping).  Newton
    from ``x0`` (the per-sample path, :func:`solve_bias`) gets there without leaving ``B``: its
    error ``e`` obeys ``e' = J^-1 ∫ (J(x) - J(x* + t e)) dt e``, so it shrinks by
    ``κ_D / (1 - κ) <= 1/2`` a step (``κ_D = |||X N| Γ |K|||_w <=`` :data:`DEVICE_CONTRACTION`),
    and every iterate is within ``2 η / (1 - κ) <= 1`` of ``x0`` in the norm, where no device
    limits its step.  So the sample's small-signal values are the nominal path's to
    :data:`EXACT_RTOL`.  Rounding enters as a-priori bounds: of the residual's evaluation in
    ``η``, of ``G0 + Σ_j δ_j dG_j`` (the per-sample path's own matrix) in ``κ``; the factor 2 is
    the margin for the rest.

    Attributes
    ----------
    active
        False: the test proves no sample (no ball was found).
    weights
        ``w`` (positive, ``(n,)``), the box's half-widths.
    offset, floor, fixed
        Per unknown, over ``w``: ``X F(x0)`` of the nominal circuit, the rounding bound of its
        evaluation, and the part of ``κ`` that does not depend on the sample (``|I - X A|`` and
        the devices'); ``(n,)`` each.
    matrix
        ``(2k, 3n)``: ``[δ, |δ|]`` times it gives, per unknown over ``w``, the change of
        ``X F(x0)``, the rounding bound of the change, and ``κ``'s part of the sample.
    columns
        The variables that enter ``matrix`` (the others, capacitors at DC, change nothing).
    coarse
        ``(η0, η1, κ0, κ1)``: ``η <= η0 + η1 d`` and ``κ <= κ0 + κ1 d`` with ``d`` a sample's
        largest ``|δ_j|`` over ``columns``, the first test (most samples need no more).
    reach
        Per variable of ``columns``, its largest part of ``κ`` per unit ``|δ_j|`` over the
        unknowns: ``κ >= |δ_j| reach_j`` rules a sample out without the full test.
    """

    active: bool
    weights: np.ndarray
    offset: np.ndarray
    floor: np.ndarray
    fixed: np.ndarray
    matrix: np.ndarray
    columns: np.ndarray
    coarse: tuple[float, float, float, float]
    reach: np.ndarray

    def proves(self, model: BiasModel, factors: np.ndarray) -> np.ndarray:
        """Which samples the bound proves keep the nominal linearization, ``(m,)`` of bool.

        Parameters
        ----------
        model
            The :class:`BiasModel` the bound was built for.
        factors
            ``(m, k)`` factors of the samples.
        """
        factors = np.asarray(factors, dtype=float)
        if not self.active or factors.shape[0] == 0:
            return np.zeros(factors.shape[0], dtype=bool)
        # samples along the last axis (a block's factors are contiguous per column): every
        # reduction below runs over a few long rows rather than many short ones
        columns = factors.T[self.columns]
        with np.errstate(all="ignore"):
            delta = np.where(model.inverse[self.columns, None], 1.0 / columns, columns) - 1.0
            size = np.abs(delta)
            eta0, eta1, kappa0, kappa1 = self.coarse
            largest = np.max(size, axis=0, initial=0.0)
            kappa = kappa0 + kappa1 * largest
            proved = (kappa <= CONTRACTION) & (eta0 + eta1 * largest <= 0.5 * (1.0 - kappa))
            # κ is at least every single term |δ_j| spread_ji: a sample over the limit by one of them
            # alone (an E-series candidate far from nominal) cannot pass the full test either
            hopeless = np.max(size * self.reach[:, None], axis=0, initial=0.0) > CONTRACTION
            rest = np.flatnonzero(~proved & ~hopeless)
            if rest.size == 0:
                return proved
            k = self.matrix.shape[0] // 2
            n = self.weights.size
            parts = self.matrix[np.r_[self.columns, k + self.columns]].T @ np.concatenate(
                [delta[:, rest], size[:, rest]])  # one product: (3n, rest)
            kappa = np.max(parts[2 * n:] + self.fixed[:, None], axis=0)
            eta = np.max(np.abs(parts[:n] + self.offset[:, None]) + parts[n:2 * n] + self.floor[:, None], axis=0)
            proved[rest] = (kappa <= CONTRACTION) & (eta <= 0.5 * (1.0 - kappa))
            return proved


def _perron(matrix: np.ndarray) -> np.ndarray:
    """The Perron vector (positive, largest entry 1) of a nonnegative matrix, lifted to be irreducible."""
    n = matrix.shape[0]
    scale = float(np.max(matrix)) if matrix.size and np.max(matrix) > 0 else 1.0
    lifted = matrix / scale + 1e-9 / n
    values, vectors = np.linalg.eig(lifted)
    w = np.abs(vectors[:, np.argmax(values.real)].real)
    if not (np.all(np.isfinite(w)) and np.max(w) > 0):
        return np.ones(n)
    w = w / np.max(w)
    return np.where(w > 0, w, np.finfo(float).tiny ** 0.5)


def _device_margin(model: BiasModel, u0: np.ndarray, g0: np.ndarray, half: np.ndarray,
                   nominal_values: Mapping[str, Mapping[str, float]]) -> np.ndarray | None:
    """``Γ`` ``(O, P)`` of the box ``u0 ± half``, or None where the box proves nothing.

    None when a device has no :data:`JACOBIAN_RANGES` entry or its bound fails there, or when a
    device the output depends on has, at a corner of its Jacobian ranges, a small-signal value
    not the nominal path's to :data:`EXACT_RTOL`.
    """
    system = model.system
    spread = np.zeros((system.port_count, system.control_count))
    for d, device in enumerate(system.devices):
        ranges = JACOBIAN_RANGES.get(getattr(device.module, "__name__", ""))
        if ranges is None:
            return None
        c0, c1 = system.control_offsets[d], system.control_offsets[d + 1]
        o0, o1 = system.output_offsets[d], system.output_offsets[d + 1]
        with np.errstate(all="ignore"):
            found = ranges(device.module, u0[c0:c1] - half[c0:c1], u0[c0:c1] + half[c0:c1], system.parameters[d])
        if found is None:
            return None
        g_lo, g_hi, cq_lo, cq_hi = (np.asarray(a, dtype=float) for a in found)
        here = g0[o0:o1, c0:c1]
        if not (np.all(np.isfinite(g_hi - g_lo)) and np.all(np.isfinite(cq_hi - cq_lo))
                and np.all(g_lo <= here) and np.all(here <= g_hi) and np.all(cq_lo <= cq_hi)):
            return None
        spread[o0:o1, c0:c1] = g_hi - g_lo
        reference = nominal_values.get(device.element.lower())
        if reference is None:  # the output does not depend on this device's small-signal values
            continue
        low = np.concatenate([g_lo.ravel(), cq_lo.ravel()])
        high = np.concatenate([g_hi.ravel(), cq_hi.ravel()])
        moving = np.flatnonzero(low != high)
        if moving.size > 10:
            return None
        corners = np.broadcast_to(low, (1 << moving.size, low.size)).copy()
        for bit, entry in enumerate(moving):
            pick = (np.arange(corners.shape[0]) >> bit) & 1 == 1
            corners[pick, entry] = high[entry]
        size = g_lo.size
        fields = _device_values(system, d, corners[:, :size].reshape((-1,) + g_lo.shape),
                                corners[:, size:].reshape((-1,) + g_lo.shape))
        if not _keeps(fields, reference, corners.shape[0]).all():
            return None
    return spread


def _typical_deviation(model: BiasModel) -> np.ndarray:
    """``τ_j``: the largest ``|δ_j|`` of :data:`REFERENCE_SAMPLES` draws of seed 0 (the ball's shape only)."""
    try:
        factors = model.resolved.sample(0, 0, REFERENCE_SAMPLES)[0]
    except Exception:  # noqa: BLE001 (a sampler that cannot draw here: a fixed guess; proofs unaffected)
        return np.full(model.dG.shape[0], 0.05)
    return np.max(np.abs(model.variables(factors)), axis=0, initial=0.0)


def exactness_bound(model: BiasModel, nominal_values: Mapping[str, Mapping[str, float]]) -> ExactnessBound:
    """The :class:`ExactnessBound` of ``model`` for ``nominal_values`` (:func:`nominal_is_exact` keeps it).

    Parameters
    ----------
    model
        From :func:`bias_model`.
    nominal_values
        As for :func:`nominal_is_exact`.

    Returns
    -------
    ExactnessBound
        Not ``active`` when nothing can be proved a priori (a device without
        :data:`JACOBIAN_RANGES`, a device the output depends on whose nominal operating point
        does not give the nominal path's values, a singular nominal Jacobian).
    """
    system, K, N = model.system, model.incidence, model.system.injection
    n, k = system.size, model.dG.shape[0]
    x0 = np.asarray(model.nominal_solution, dtype=float)
    u0 = K @ x0
    c0, g0 = np.zeros(system.port_count), np.zeros((system.port_count, system.control_count))
    for d, device in enumerate(system.devices):
        c_0, c_1 = system.control_offsets[d], system.control_offsets[d + 1]
        o_0, o_1 = system.output_offsets[d], system.output_offsets[d + 1]
        own_c, own_g, _cq = _evaluate_points(device.module, u0[None, c_0:c_1], system.parameters[d])
        c0[o_0:o_1], g0[o_0:o_1, c_0:c_1] = own_c[0], own_g[0]
    A = model.G0 - N @ g0 @ K
    none = ExactnessBound(False, np.ones(n), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros((2 * k, 3 * n)),
                          np.arange(k), (np.inf, np.inf, np.inf, np.inf), np.zeros(k))
    try:
        X = np.linalg.inv(A)
    except np.linalg.LinAlgError:
        return none
    if not np.all(np.isfinite(X)):
        return none
    absX = np.abs(X)
    residual = model.G0 @ x0 - model.b0 - N @ c0
    changes = model.dG @ x0 - model.db  # (k, n): the residual's change per unit of each variable
    gamma = 4.0 * (n + k + 4) * np.finfo(float).eps
    floor = gamma * (absX @ (np.abs(model.G0) @ np.abs(x0) + np.abs(model.b0) + np.abs(N) @ np.abs(c0)
                             + np.abs(residual)))
    rounding = gamma * ((np.abs(model.dG) @ np.abs(x0) + np.abs(model.db)) @ absX.T)
    slope = changes @ X.T
    moves = np.abs(X @ model.dG)  # (k, n, n): |X dG_j|
    # |I - X A| (X is A's inverse to rounding), and the rounding of the per-sample path's G, which is
    # the affine model's in floating point (G0 + Σ δ_j dG_j, rounded): both join the contraction
    inexact = np.abs(np.eye(n) - X @ A) + gamma * (absX @ np.abs(model.G0))
    # The ball's shape: the displacement a priori of the samples within τ, from the residual's
    # change (scaled by the search below) and from rounding (not scaled), each pushed through the
    # coupling so that 2 M v <= v; plus a little of the coupling's Perron vector, so that v > 0.
    tau = _typical_deviation(model)
    coupling = inexact + np.tensordot(tau, moves, axes=1)
    typical = np.stack([np.abs(X @ residual) + tau @ np.abs(slope), floor + tau @ rounding], axis=1)
    with np.errstate(all="ignore"):
        try:
            shapes = np.linalg.solve(np.eye(n) - 2.0 * coupling, 4.0 * typical)
        except np.linalg.LinAlgError:
            shapes = np.full((n, 2), np.nan)
    if not (np.all(np.isfinite(shapes)) and np.all(shapes >= typical)):
        shapes = np.zeros((n, 2))  # the coupling is too strong for a sub-invariant shape
    moving, still = shapes[:, 0], shapes[:, 1]
    perron = _perron(moves.sum(axis=0) + inexact)
    moving = moving + (1e-6 * np.max(moving) if np.max(moving) > 0 else 1.0) * perron
    absK = np.abs(K)
    XN = np.abs(X @ N)

    def devices(scale: float) -> tuple[np.ndarray, np.ndarray] | None:
        """The ball ``scale * moving + still`` and the devices' contraction per unknown (None: no proof)."""
        w = scale * moving + still
        w = np.where(w > 0, w, perron * np.finfo(float).tiny)
        margin = _device_margin(model, u0, g0, absK @ w, nominal_values)
        if margin is None:
            return None
        part = (XN @ (margin @ (absK @ w))) / w
        return (w, part) if np.max(part, initial=0.0) <= DEVICE_CONTRACTION else None

    # a large scale at which the devices' ranges still prove it: the largest power of two (bisected
    # over the exponents: a larger box never narrows a range), then halved intervals
    if devices(0.0) is None:
        return none
    below, above = -1075, 1001  # 2**below passes (or is 0), 2**above is not tried
    while above - below > 1:
        middle = (below + above) // 2
        if devices(2.0 ** middle) is not None:
            below = middle
        else:
            above = middle
    if below == -1075:
        return none
    low, high = 2.0 ** below, 2.0 ** above
    for _ in range(8):
        middle = 0.5 * (low + high)
        if middle in (low, high):
            break
        if devices(middle) is not None:
            low = middle
        else:
            high = middle
    w, device_part = devices(low)
    # An unknown no toleranced stamp and no device control reads (a source's branch current, a
    # node held by a source alone) moves the others through rounding only: the ball may be
    # as wide there as keeps that term below 1e-3 of every other row's (one width for all of them,
    # at most 1e50 times the others': quotients stay normal numbers, subnormal ones are slow).
    free = ~np.any(model.dG != 0, axis=(0, 1)) & ~np.any(K != 0, axis=0)
    if free.any():
        block = inexact[np.ix_(~free, free)]
        others = w[~free][:, None]
        with np.errstate(divide="ignore"):
            widest = np.min(np.where(block > 0, 1e-3 * others / (n * block), np.inf), initial=np.inf)
        narrow = w.copy()
        w[free] = max(np.max(w[free]), min(widest, 1e50 * np.max(w[~free], initial=1.0)))  # normal numbers
        device_part = device_part * narrow / w  # a free unknown is no control: the same margins
    matrix = np.zeros((2 * k, 3 * n))
    matrix[:k, :n] = slope / w
    matrix[k:, n:2 * n] = rounding / w
    matrix[k:, 2 * n:] = ((moves + gamma * (absX @ np.abs(model.dG))) @ w) / w
    offset, floor = (X @ residual) / w, floor / w
    fixed = (inexact @ w) / w + device_part
    columns = np.flatnonzero(np.any(matrix[:k] != 0, axis=1) | np.any(matrix[k:] != 0, axis=1))
    coarse = (float(np.max(np.abs(offset) + floor)),
              float(np.max(np.abs(matrix[:k, :n]).sum(axis=0) + matrix[k:, n:2 * n].sum(axis=0))),
              float(np.max(fixed)), float(np.max(matrix[k:, 2 * n:].sum(axis=0))))
    reach = np.max(matrix[k + columns, 2 * n:], axis=1, initial=0.0)
    return ExactnessBound(True, w, offset, floor, fixed, matrix, columns, coarse, reach)


def _cached_bound(model: BiasModel, nominal_values: Mapping[str, Mapping[str, float]]) -> ExactnessBound:
    """:func:`exactness_bound`, built once per model and set of nominal values."""
    key = repr(sorted((name, sorted(fields.items())) for name, fields in nominal_values.items()))
    if key not in model.bounds:
        model.bounds[key] = exactness_bound(model, nominal_values)
    return model.bounds[key]


def nominal_is_exact(model: BiasModel, factors: np.ndarray,
                     nominal_values: Mapping[str, Mapping[str, float]]) -> np.ndarray:
    """The samples whose small-signal values are the nominal path's, to :data:`EXACT_RTOL`, ``(m,)``.

    First the a-priori test (:func:`exactness_bound`, no solve: a few products of the factors
    with precomputed ``(k, n)`` matrices): a sample it proves keeps the nominal linearization.
    The others get two Newton steps from the nominal operating point, batched (no limiting, no
    convergence loop): a sample passes when the small-signal values of every device at both
    iterates equal ``nominal_values`` within :data:`EXACT_RTOL` (relative).  Newton then stays
    in the region where the device equations give the nominal path's linearization, and the
    operating point it converges to has those values: an op-amp's input-stage slope within
    1e-12 of the one used, its clamp inactive; a diode's conductance unchanged.  A sample that
    fails both is not necessarily different; it is solved (:func:`small_signal_values`).

    Parameters
    ----------
    model
        From :func:`bias_model`.
    factors
        ``(m, k)`` factors of the samples.
    nominal_values
        ``{path: {name: value}}``: the small-signal values the nominal path gives each
        nonlinear element the output depends on (its nominal linearization, or an op-amp's
        own A0 and GBW); elements not named are not checked.

    Returns
    -------
    numpy.ndarray of bool

    Examples
    --------
    A follower at 0 V DC keeps its op-amp's input stage at ``vd = 0`` whatever its resistors; a
    DC input moves it (the input-stage slope then leaves A0 by more than 1e-12):

    >>> from circuitlab.netlist.circuit import Circuit
    >>> from circuitlab.tolerance.sampling import as_tolerance_set
    >>> text = "f\\nV1 in 0 dc {} ac 1\\nR1 in p 10k\\nX1 p out out TL074\\nR2 out 0 10k\\n"
    >>> opamp = {"x1": {"a0": 200000.0, "gbw": 3000000.0}}
    >>> factors = np.array([[1.0, 1.0], [0.9, 1.1]])
    >>> for dc in (0, 5):
    ...     follower = Circuit.from_spice(text.format(dc))
    ...     model = bias_model(follower, as_tolerance_set({"R*": "5%"}).resolve(follower))
    ...     print(nominal_is_exact(model, factors, opamp).tolist())
    [True, True]
    [False, False]
    """
    factors = np.asarray(factors, dtype=float)
    passed = _cached_bound(model, nominal_values).proves(model, factors)
    rest = np.flatnonzero(~passed)
    if rest.size:
        # the Newton check holds a dense (m, n, n) Jacobian stack: blocks of at most ~32 MiB of it
        size = model.system.size
        block = max(1, (1 << 22) // max(1, size * size))
        for start in range(0, rest.size, block):
            rows = rest[start:start + block]
            passed[rows] = _newton_check(model, factors[rows], nominal_values)
    return passed


def _newton_check(model: BiasModel, factors: np.ndarray,
                  nominal_values: Mapping[str, Mapping[str, float]]) -> np.ndarray:
    """Two batched Newton steps from the nominal operating point (see :func:`nominal_is_exact`)."""
    factors = np.asarray(factors, dtype=float)
    m = factors.shape[0]
    G, b = model.matrices(factors)
    K = model.incidence
    x = np.broadcast_to(model.nominal_solution, (m, model.system.size))
    passed = np.ones(m, dtype=bool)
    u = x @ K.T
    c, g, _cq = _evaluate(model, u)
    for _step_number in range(2):
        x = _step(model, G, b, u, c, g)
        passed &= np.all(np.isfinite(x), axis=1)
        u = np.where(np.isfinite(x), x, 0.0) @ K.T
        c, g, cq = _evaluate(model, u)
        values = _linearization(model, g, cq)
        for key, fields in values.items():
            reference = nominal_values.get(key)
            if reference is not None:  # else the output does not depend on this device's values
                passed &= _keeps(fields, reference, m)
        if not passed.any():
            break
    return passed
