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
linearization exactly (two Newton steps from the nominal operating point whose small-signal
values both equal the nominal path's to :data:`EXACT_RTOL`): ``bias="auto"`` of
:func:`~circuitlab.tolerance.montecarlo.monte_carlo` solves only the others.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from circuitlab.tolerance.device_batch import evaluate_samples, limit_samples

__all__ = ["BiasModel", "bias_model", "solve_bias", "small_signal_values", "nominal_is_exact",
           "MAX_ITERATIONS", "EXACT_RTOL", "NotAffine"]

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


def _linearization(model: BiasModel, g: np.ndarray, cq: np.ndarray) -> dict[str, dict[str, np.ndarray]]:
    """Each device's ``small_signal`` values (or its Jacobian blocks) of every sample, ``(m,)`` arrays."""
    system = model.system
    m = g.shape[0]
    result: dict[str, dict[str, np.ndarray]] = {}
    for d, device in enumerate(system.devices):
        c0, c1 = system.control_offsets[d], system.control_offsets[d + 1]
        o0, o1 = system.output_offsets[d], system.output_offsets[d + 1]
        block_g, block_cq = g[:, o0:o1, c0:c1], cq[:, o0:o1, c0:c1]
        hook = getattr(device.module, "small_signal", None)
        fields: dict[str, np.ndarray] = {}
        if hook is None:  # the Jacobian blocks themselves, as small_signal.linearize gives them
            for k in range(o1 - o0):
                for j in range(c1 - c0):
                    fields[f"g{k}_{j}"] = np.array(block_g[:, k, j])
            for k in range(o1 - o0):
                for j in range(c1 - c0):
                    fields[f"cq{k}_{j}"] = np.array(block_cq[:, k, j])
        else:
            # the hook once per distinct pair of blocks (a batch whose bias does not move has one)
            blocks = np.concatenate([block_g.reshape(m, -1), block_cq.reshape(m, -1)], axis=1)
            if m and np.array_equal(blocks, np.broadcast_to(blocks[0], blocks.shape)):
                distinct, inverse = blocks[:1], np.zeros(m, dtype=np.intp)
            else:
                distinct, inverse = np.unique(blocks, axis=0, return_inverse=True)
                inverse = inverse.reshape(-1)
            size = (o1 - o0) * (c1 - c0)
            shape = (o1 - o0, c1 - c0)
            for row, pair in enumerate(distinct):
                values = hook(pair[:size].reshape(shape), pair[size:].reshape(shape), system.parameters[d])
                for name, value in values.items():
                    fields.setdefault(name, np.empty(distinct.shape[0]))[row] = value
            fields = {name: column[inverse] for name, column in fields.items()}
        result[device.element.lower()] = fields
    return result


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


def nominal_is_exact(model: BiasModel, factors: np.ndarray,
                     nominal_values: Mapping[str, Mapping[str, float]]) -> np.ndarray:
    """The samples whose small-signal values are the nominal path's, to :data:`EXACT_RTOL`, ``(m,)``.

    Two Newton steps from the nominal operating point, batched (no limiting, no convergence
    loop): a sample passes when the small-signal values of every device at both iterates
    equal ``nominal_values`` within :data:`EXACT_RTOL` (relative).  Newton then stays in the
    region where the device equations give the nominal path's linearization, and the operating
    point it converges to has those values: an op-amp's input-stage slope within 1e-12 of the
    one used, its clamp inactive; a diode's conductance unchanged.  A sample that fails is not
    necessarily different; it is solved (:func:`small_signal_values`).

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
    """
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
            if reference is None:  # the output does not depend on this device's small-signal values
                continue
            for name, own in fields.items():
                value = reference.get(name)
                if value is None:
                    passed[:] = False
                    continue
                value = np.asarray(value, dtype=float)
                passed &= np.abs(own - value) <= EXACT_RTOL * np.abs(value)
        if not passed.any():
            break
    return passed
