"""Batched response evaluators: the Monte Carlo axis through the circuit equations.

Two interchangeable evaluators give, for a block of factor samples
``value / nominal`` of shape ``(n, k)``, the response ``V(node)`` to the AC
sources at shared or per-sample frequencies, the poles, and DC outputs.

``MnaEvaluator`` (general)
    Assembles the batched MNA matrices (``circuit.flatten(values=arrays)``)
    and solves them (``numpy.linalg.solve`` on a stack); handles everything the
    analyses handle, including .param tolerances and nonlinear circuits.  AC
    responses of a circuit with diodes use the small-signal model at the
    *nominal* operating point (not re-solved per sample); DC outputs come from
    the nonlinear DC solver for every sample the linear solve cannot answer
    (biased diodes, op-amp outputs beyond their swing; see ``dc_output``).

``RationalEvaluator`` (fast)
    The transfer function as a rational function of ``s`` whose coefficients
    are polynomials in the element values, evaluated for all samples with one
    small matrix product.  It rests on a property of MNA: every R, C, L and
    controlled-source value enters ``G + sC`` through a rank-one stamp, so the
    determinant ``D = det(G + sC)`` and the numerator
    ``N = -det([[G + sC, b], [c^T, 0]])`` (``H = N / D`` by Cramer's rule)
    are *multilinear* in the variables ``x_i`` (``1/R``, ``C``, ``L``, gains)
    and in the capacitive stamps ``s * C_j`` of the fixed parts.  Evaluating
    both determinants at the ``2^V`` corners ``x_i ∈ {0, nominal_i}`` (``V``
    variables, at a real reference frequency ``s0``) and applying the Möbius
    transform gives the exact coefficient of every monomial; structurally
    zero monomials (noise at the rounding level) are dropped.  A sample then
    needs only the products of its normalized values for the monomials that
    remain (22 for the slip stage).  The model is validated against
    ``MnaEvaluator`` on random and corner samples at the frequencies the
    metric uses before it is used (relative error <= ``RATIONAL_RTOL``); when
    validation fails, or the circuit has more than ``max_variables``
    variables, the MNA evaluator is used instead.

``HybridEvaluator`` (``bias="per_sample"``, nonlinear circuits)
    Every sample linearized at its own operating point, the whole batch at once
    (:mod:`circuitlab.tolerance.batched_bias`); the rational model, with each
    linear-region op-amp's small-signal gain as one more variable, evaluates
    the samples it can represent, batched MNA the rest (an active output
    clamp, a diode whose bias moved).

``AutoBiasEvaluator`` (``bias="auto"``, the default, nonlinear circuits)
    The nominal path (rational or MNA, one linearization) for the samples a
    cheap batched check proves keep the nominal small-signal values
    (:func:`~circuitlab.tolerance.batched_bias.nominal_is_exact`: an a-priori
    bound without a solve, two Newton steps where it cannot decide), the
    per-sample path for the others: every sample exact, at the nominal path's
    speed where the bias does not move.

All return complex responses with the batch axis first.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import field
from typing import Any

import numpy as np

from circuitlab.analysis.dense import DenseStamper
from circuitlab.budgets import require_memory
from circuitlab.analysis.linear import output_vector, singular_matrix_error
from circuitlab.analysis.mna import assemble
from circuitlab.analysis.swing import outside_swing
from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError, warn_numerical
from circuitlab.netlist import registry
from circuitlab.tolerance.sampling import ResolvedTolerances

__all__ = [
    "AutoBiasEvaluator",
    "BIAS_MODES",
    "HYBRID_RTOL",
    "HybridEvaluator",
    "RATIONAL_RTOL",
    "MnaEvaluator",
    "RationalEvaluator",
    "build_evaluator",
    "characteristic_frequency",
]

#: acceptance tolerance of the rational model against batched MNA solves
RATIONAL_RTOL = 1e-9
#: how the small-signal values of diodes and limited op-amps are found: "auto" (the nominal
#: linearization for the samples proved to keep it, each other sample at its own operating
#: point), "nominal" (at the nominal operating point, once: wrong for a sample whose bias moved)
#: or "per_sample" (each sample at its own, :mod:`.batched_bias`)
BIAS_MODES = ("auto", "nominal", "per_sample")
CONDITION_LIMIT = 1e13
#: a batched linear DC output is accepted for a circuit with diodes when it is this close to the
#: nonlinear solution (relative, plus ``DC_ATOL`` volts) at the probe samples
DC_RTOL = 1e-7
DC_ATOL = 1e-9


# ------------------------------------------------------------------ helpers
def _element_stamp(flat, flat_element, values: Mapping[str, Any], system=None) -> tuple[np.ndarray, np.ndarray]:
    """Dense (G, C) contribution of one flat element with the given values.

    With ``system`` (the assembled MNA system) the matrices have its size, and a device
    whose small-signal values keep internal nodes stamps over them as ``assemble`` does.
    """
    from circuitlab.analysis.mna import internal_node_count, stamp_internal_device

    size = flat.size if system is None else system.size
    stamper = DenseStamper(size, refusal="the rational evaluator stamps one value per element")
    if system is not None and internal_node_count(values):
        stamp_internal_device(flat, flat_element, values, system.internal_nodes, stamper)
        return stamper.G, stamper.C
    nodes = tuple(flat.node(n) for n in flat_element.nodes)
    branches = flat.branch_index[flat_element.path.lower()]
    flat_element.element.stamp(stamper, nodes, branches, values, flat.branch_resolver(flat_element.path))
    return stamper.G, stamper.C


def _excitation(system, source: str | None) -> np.ndarray:
    b = system.excitation(source) if source is not None else system.b_ac
    if not np.any(b):
        raise AnalysisError("no AC excitation: give a source an 'ac 1' value or name one with source=",
                            source=system.flat.circuit.source)
    return np.asarray(b, dtype=complex)


def characteristic_frequency(G: np.ndarray, C: np.ndarray) -> float:
    """Geometric mean of the pole magnitudes ``1/|mu|`` (rad/s), ``mu`` the eigenvalues of ``G^-1 C``.

    1.0 when ``G`` is singular or there are no poles; numpy only (no scipy on the Monte Carlo path).

    Parameters
    ----------
    G, C
        Nominal MNA conductance and capacitance matrices, ``(n, n)``.

    Examples
    --------
    >>> round(characteristic_frequency(np.array([[1e-3]]), np.array([[1e-7]])))  # 1/RC of 1 kOhm, 100 nF
    10000
    """
    try:
        mu = np.linalg.eigvals(np.linalg.solve(G, C))
    except np.linalg.LinAlgError:
        return 1.0
    magnitude = np.abs(mu)
    if not magnitude.size or magnitude.max() == 0:
        return 1.0
    magnitude = magnitude[magnitude > 1e-12 * magnitude.max()]
    return float(np.exp(-np.mean(np.log(magnitude))))


def _check_conditioning(matrix: np.ndarray, what: str) -> None:
    condition = float(np.linalg.cond(matrix))
    if not np.isfinite(condition) or condition > CONDITION_LIMIT:
        warn_numerical(f"the nominal {what} matrix is ill-conditioned (condition number "
                       f"{condition:.3g}): Monte Carlo results may have lost most of their digits")


def _solve(matrices: np.ndarray, rhs: np.ndarray, what: str, flat: Any,
           frequencies: np.ndarray | None = None) -> np.ndarray:
    try:
        return np.linalg.solve(matrices, rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        # the first singular sample is diagnosed: its floating node or source loop, at its card
        raise singular_matrix_error(matrices, what, flat, frequency=frequencies) from None


def _clipped_samples(flat: Any, solution: np.ndarray) -> np.ndarray:
    """Samples (shape ``(n,)``) in which a swing-limited op-amp's linear DC output is out of its swing."""
    mask = np.zeros(solution.shape[0], dtype=bool)
    for clips in outside_swing(flat, solution).values():
        mask |= clips
    return mask


def nominal_linearization(circuit: Any, *, node: str | None = None, reference: str | None = None,
                          source: str | None = None) -> dict[str, dict[str, Any]] | None:
    """Small-signal values of the nonlinear elements at the nominal operating point (None if none).

    Diodes and limited (TL074) op-amps are linearized once at the nominal DC operating point
    (:func:`circuitlab.analysis.small_signal.linearize`), not per sample, and a
    :class:`~circuitlab.errors.NumericalWarning` names them; a limited op-amp in its linear
    region keeps its own per-sample values (its linearization equals them to ``1e-6``).

    Parameters
    ----------
    circuit
        A :class:`~circuitlab.netlist.circuit.Circuit` at nominal values.
    node, reference, source
        The output the batch evaluates.  When given, the warning names only the
        elements whose small-signal values the output actually depends on
        (checked by doubling each one's values and comparing the nominal response
        at five frequencies around the circuit's poles to 1e-12): the slip
        stage's ``V(out)``, driven by an op-amp output, does not see the
        rectifier diode behind it, so nothing is approximated there.

    Returns
    -------
    dict or None
        ``{path (lower case): {name: value}}`` for :func:`circuitlab.analysis.mna.assemble`,
        or ``None`` when no element needs a linearization.
    """
    flat = circuit.flatten()
    if flat.is_linear:
        return None
    try:
        from circuitlab.analysis.small_signal import linearize, nonlinear_elements
    except ImportError:
        raise AnalysisError("the circuit has nonlinear devices and no small-signal linearization "
                            "is available (circuitlab.analysis.small_signal)") from None
    values = {key.lower(): dict(value) for key, value in linearize(flat).items()}
    for element in nonlinear_elements(flat):
        key = element.path.lower()
        if not element.element.linear or key not in values:
            continue  # a diode: always its operating-point values
        model = element.values
        if all(math.isclose(values[key][name], float(np.asarray(model[name])), rel_tol=1e-6)
               for name in ("a0", "gbw")):
            del values[key]  # a limited op-amp in its linear region: its own (per-sample) values
    if not values:
        return None
    seen = values if node is None else _influential(flat, values, node, reference, source)
    if not seen:
        return values
    names = ", ".join(f.path for f in flat.elements if f.path.lower() in seen)
    warn_numerical(
        f"nonlinear element(s) {names} are linearized once, at the nominal DC operating point: "
        "every sample of the batch uses these small-signal values (the operating point is not "
        "solved per sample; ac_analysis with array values does that)",
        stacklevel=1)  # attributed here: shown once, although both evaluators are built
    return values


def _influential(flat: Any, values: Mapping[str, Mapping[str, Any]], node: str,
                 reference: str | None, source: str | None) -> set[str]:
    """The keys of ``values`` whose small-signal values change the response at ``node``."""
    frequencies: list[np.ndarray] = []  # fixed by the nominal system, shared by every comparison

    def response(overrides: Mapping[str, Mapping[str, Any]]) -> np.ndarray:
        system = assemble(flat, overrides)
        b = _excitation(system, source)
        c = system.pad(output_vector(flat, node, reference))  # zero at devices' internal nodes
        if not frequencies:
            scale = characteristic_frequency(system.G, system.C)
            frequencies.append(1j * scale * np.array([1e-2, 1e-1, 1.0, 1e1, 1e2]))
        s = frequencies[0]
        x = np.linalg.solve(system.G[None] + s[:, None, None] * system.C[None],
                            np.broadcast_to(b, (s.size, b.size))[..., None])
        return x[..., 0] @ c

    try:
        base = response(values)
    except (np.linalg.LinAlgError, AnalysisError):
        return set(values)
    influential = set()
    for key in values:
        doubled = {k: dict(v) for k, v in values.items()}
        doubled[key] = {name: 2.0 * value if isinstance(value, (int, float)) and value else value
                        for name, value in values[key].items()}
        try:
            changed = response(doubled)
        except (np.linalg.LinAlgError, AnalysisError):
            influential.add(key)
            continue
        if np.any(np.abs(changed - base) > 1e-12 * np.maximum(np.abs(base), 1e-300)):
            influential.add(key)
    return influential


# -------------------------------------------------------------------- MNA
@dataclass(frozen=True)
class MnaEvaluator:
    """Batched MNA solves of ``circuit`` with toleranced values (general evaluator)."""

    circuit: Any
    resolved: ResolvedTolerances
    node: str
    reference: str | None = None
    source: str | None = None
    ideal_opamps: bool = False
    bias: str = "nominal"
    method: str = field(default="mna", init=False)

    overrides: Mapping[str, Mapping[str, Any]] | None = field(default=None, init=False)
    bias_model: Any = field(default=None, init=False, repr=False)
    # the last batch's per-sample small-signal values: a metric binds the same batch several times
    _bias_cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.bias not in ("nominal", "per_sample"):  # "auto" combines two of these (build_evaluator)
            raise AnalysisError(f"unknown bias {self.bias!r} (use {', '.join(BIAS_MODES)})")
        if self.ideal_opamps:
            from circuitlab.analysis.linear import ideal_opamp_circuit

            object.__setattr__(self, "circuit", ideal_opamp_circuit(self.circuit))
        if self.per_sample_bias:
            from circuitlab.tolerance.batched_bias import NotAffine, bias_model

            try:
                object.__setattr__(self, "bias_model", bias_model(self.circuit, self.resolved))
            except NotAffine:
                pass  # every batch is linearized one operating point per sample (linearize_batch)
            return
        object.__setattr__(self, "overrides", nominal_linearization(
            self.circuit, node=self.node, reference=self.reference, source=self.source))

    @functools.cached_property
    def per_sample_bias(self) -> bool:
        """Whether every sample is linearized at its own operating point (``bias="per_sample"``, nonlinear)."""
        return self.bias == "per_sample" and not self.circuit.flatten().is_linear

    def sample_overrides(self, factors: np.ndarray, flat: Any,
                         extra_values: Mapping[str, Any] | None) -> Mapping[str, Mapping[str, Any]] | None:
        """Small-signal values of the nonlinear elements for a batch (``None``: the model's own)."""
        if not self.per_sample_bias:
            return self.overrides
        if self.bias_model is not None and not extra_values:
            from circuitlab.tolerance.batched_bias import small_signal_values

            factors = np.ascontiguousarray(factors, dtype=float)
            key = (factors.shape, factors.tobytes())
            if key not in self._bias_cache:
                self._bias_cache.clear()
                self._bias_cache[key] = small_signal_values(self.bias_model, factors)
            return self._bias_cache[key]
        from circuitlab.analysis.small_signal import linearize_batch

        return linearize_batch(flat)

    def bind(self, factors: np.ndarray, extra_values: Mapping[str, Any] | None = None) -> "_BoundMna":
        """Assemble the batch of ``factors`` (shape ``(n, k)``)."""
        return _BoundMna(self, np.asarray(factors, dtype=float), extra_values)

    def nominal(self) -> "_BoundMna":
        """The nominal circuit as a batch of one."""
        return self.bind(np.ones((1, self.resolved.size)))


class _BoundMna:
    def __init__(self, evaluator: MnaEvaluator, factors: np.ndarray,
                 extra_values: Mapping[str, Any] | None) -> None:
        self.evaluator = evaluator
        self.n = factors.shape[0]
        values = evaluator.resolved.values(factors)
        if extra_values:
            values.update(extra_values)
        self.values = values
        flat = evaluator.circuit.flatten(values)
        self.flat = flat
        system = assemble(flat, evaluator.sample_overrides(factors, flat, extra_values))
        batch = system.batch_shape
        self.G = np.broadcast_to(system.G, batch + system.G.shape[-2:]) if batch else system.G[None]
        self.C = np.broadcast_to(system.C, self.G.shape) if batch else system.C[None]
        self.system = system
        self.c = system.pad(output_vector(flat, evaluator.node, evaluator.reference))
        self._b = None

    @property
    def b(self) -> np.ndarray:
        if self._b is None:
            b = _excitation(self.system, self.evaluator.source)
            self._b = np.broadcast_to(b, self.G.shape[:-1])
        return self._b

    def response(self, frequencies: np.ndarray) -> np.ndarray:
        """Response at shared frequencies (shape ``(m,)``) -> ``(n, m)``; or per sample ``(n, m)``."""
        frequencies = np.asarray(frequencies, dtype=float)
        omega = 2 * np.pi * frequencies
        if omega.ndim == 1:
            omega = np.broadcast_to(omega, (self.G.shape[0], omega.size))
        size = self.G.shape[-1]
        # the stacked matrices, their factorization and the right-hand sides
        require_memory(float(omega.size) * size * (size + 2) * 16.0 * 2,
                       f"the batched AC solve ({omega.shape[0]:,} samples x {omega.shape[-1]:,} frequencies "
                       f"x {size}^2; fewer frequencies or a smaller chunk_size)")
        matrices = self.G[:, None] + 1j * omega[..., None, None] * self.C[:, None]
        rhs = np.broadcast_to(self.b[:, None, :], matrices.shape[:-1])
        solution = _solve(matrices, rhs, "AC", self.flat, frequencies if frequencies.ndim == 1 else None)
        return solution @ self.c

    response_at = response

    def magnitude_db(self, frequencies: np.ndarray) -> np.ndarray:
        """``20 log10 |H|`` at shared frequencies, ``(n, m)``."""
        with np.errstate(divide="ignore"):
            return 20.0 * np.log10(np.abs(self.response(frequencies)))

    def dc_output(self) -> np.ndarray:
        """DC value of the output, shape ``(n,)`` (capacitors open, inductors shorted).

        One batched linear solve.  Where that is not the DC answer, samples are
        solved one by one with the nonlinear DC solver
        (:func:`circuitlab.analysis.nonlinear.solve_dc`, warm-started): every
        sample whose linear output of a TL074-type op-amp lies beyond its swing,
        and every sample of a circuit with diodes unless the linearized batch
        matches the nonlinear solution (within ``DC_RTOL``) at its first, last,
        lowest and highest samples (a small-signal diode model carries no bias
        current, so it only gives the DC answer for an unbiased diode).
        """
        b = np.broadcast_to(self.system.b_dc, self.G.shape[:-1]).astype(float)
        solution = _solve(np.ascontiguousarray(self.G), b, "DC", self.flat)
        output = solution @ self.c
        redo = _clipped_samples(self.flat, np.real(solution))
        # any linearization (nominal or per sample) carries no bias current: probe the nonlinear answer
        if (self.evaluator.overrides is not None or self.evaluator.per_sample_bias) and not redo.all():
            real = np.real(output)
            probes = np.unique([0, self.n - 1, int(np.nanargmin(real)), int(np.nanargmax(real))]
                               if np.isfinite(real).any() else [0])
            exact = self._nonlinear_dc(probes)
            if np.any(np.abs(exact - real[probes]) > DC_ATOL + DC_RTOL * np.abs(exact)):
                redo[:] = True
        if redo.any():
            output = np.array(output)
            output[redo] = self._nonlinear_dc(np.flatnonzero(redo))
        return output

    def _nonlinear_dc(self, indices: np.ndarray) -> np.ndarray:
        """Output of samples ``indices`` from the nonlinear DC solver, one sample at a time."""
        from circuitlab.analysis.nonlinear import build_system, dc_waveforms, solve_dc, source_values

        evaluator = self.evaluator
        result = np.empty(len(indices))
        start = None
        for j, i in enumerate(indices):
            sample = {key: (value[i] if np.ndim(value) and np.shape(value)[0] == self.n else value)
                      for key, value in self.values.items()}
            flat = evaluator.circuit.flatten(sample)
            system = build_system(flat)
            b = system.rhs(source_values(system, waveforms=dc_waveforms(system)))
            x, _ = solve_dc(system, b, initial=start, where="DC operating point of a Monte Carlo sample")
            start = x
            result[j] = float(x[:flat.size] @ output_vector(flat, evaluator.node, evaluator.reference))
        return result

    def poles(self, count: int | None = None) -> np.ndarray:
        """Finite poles (rad/s) per sample, shape ``(n, count)``; ``count`` defaults to the nominal order."""
        mu = np.linalg.eigvals(_solve_matrix(self.G, self.C, self.flat))
        order = np.argsort(-np.abs(mu), axis=-1)
        mu = np.take_along_axis(mu, order, axis=-1)
        if count is None:
            scale = np.max(np.abs(mu), axis=-1, keepdims=True)
            finite = np.abs(mu) > 1e-12 * scale
            count = int(np.max(np.sum(finite, axis=-1)))
        with np.errstate(divide="ignore", invalid="ignore"):
            return -1.0 / mu[:, :count]


def _solve_matrix(G: np.ndarray, C: np.ndarray, flat: Any) -> np.ndarray:
    try:
        return np.linalg.solve(G, C)
    except np.linalg.LinAlgError:
        error = singular_matrix_error(G, "DC", flat)
        raise AnalysisError(f"{error.message} (poles cannot be computed)", source=error.source,
                            line=error.line, element=error.element) from None


# --------------------------------------------------------------- rational
@dataclass(frozen=True)
class RationalEvaluator:
    """``H(s) = N(s, x) / D(s, x)`` with coefficients multilinear in the normalized values ``x``.

    Attributes
    ----------
    paths
        Toleranced element paths (variables ``x_0 .. x_{k-1}``).
    inverse
        Per variable: True when ``x = nominal / value`` (resistors: the
        conductance ratio), False when ``x = value / nominal``.
    s0
        Reference angular frequency (rad/s): polynomials are in ``s / s0``.
    plan
        Monomial construction: rows ``(target, parent, variable)`` with
        ``m[target] = m[parent] * x[variable]`` (``m[0] = 1``).
    numerator, denominator
        Coefficients, shape ``(T, degree + 1)`` (monomial, power of ``s/s0``).
    """

    paths: tuple[str, ...]
    inverse: np.ndarray
    s0: float
    plan: np.ndarray
    monomial_masks: np.ndarray
    numerator: np.ndarray
    denominator: np.ndarray
    node: str
    reference: str | None = None
    source: str | None = None
    method: str = field(default="rational", init=False)

    @property
    def terms(self) -> int:
        """Number of monomials evaluated per sample."""
        return int(self.monomial_masks.size)

    def bind(self, factors: np.ndarray, extra_values: Mapping[str, Any] | None = None) -> "_BoundRational":
        """The batch of ``factors`` (shape ``(n, k)``); ``extra_values`` are not supported here."""
        if extra_values:
            raise AnalysisError("the rational evaluator takes no extra values; use method='mna'")
        return _BoundRational(self, np.asarray(factors, dtype=float))

    def nominal(self) -> "_BoundRational":
        """The nominal circuit as a batch of one."""
        return self.bind(np.ones((1, len(self.paths))))

    def coefficients_at(self, frequencies: np.ndarray) -> np.ndarray:
        """Weights ``(4 m, T)``: rows Re N, Im N, Re D, Im D for each frequency."""
        sigma = 1j * 2 * np.pi * np.asarray(frequencies, dtype=float) / self.s0
        rows = []
        for table in (self.numerator, self.denominator):
            powers = sigma[:, None] ** np.arange(table.shape[1])[None, :]  # (m, degree+1)
            weights = powers @ table.T  # (m, T)
            rows += [weights.real, weights.imag]
        return np.concatenate(rows, axis=0)


SUB_BLOCK = 2048  # samples per monomial block: table in cache, GEMM below BLAS threading
FEW_FREQUENCIES = 4  # up to this many shared frequencies: weights x monomials; more: Horner


class _BoundRational:
    def __init__(self, evaluator: RationalEvaluator, factors: np.ndarray) -> None:
        self.evaluator = evaluator
        self.n = factors.shape[0]
        columns = factors.T  # (k, n); contiguous rows when factors come from the sampler
        inverse = evaluator.inverse
        self.x = [1.0 / columns[j] if inverse[j] else columns[j] for j in range(columns.shape[0])]
        self._polynomials: tuple[np.ndarray, np.ndarray] | None = None

    def _weighted(self, weights: np.ndarray) -> np.ndarray:
        """``monomials^T @ weights^T`` for all samples, shape ``(n, rows)``, built block by block.

        Blocks are small enough for the monomial table to stay in cache and
        for each matrix product to stay below OpenBLAS's threading threshold
        (threads cost more than they give on a shared machine).
        """
        plan = self.evaluator.plan
        terms = self.evaluator.terms
        transposed = np.ascontiguousarray(weights.T)  # (T, rows)
        rows = transposed.shape[1]
        out = np.empty((self.n, rows))
        block = int(max(128, min(SUB_BLOCK, 400_000 // max(terms * rows, 1))))
        for start in range(0, self.n, block):
            stop = min(start + block, self.n)
            monomials = np.empty((terms, stop - start))
            monomials[0] = 1.0
            x = [row[start:stop] for row in self.x]
            for target, parent, variable in plan:
                np.multiply(monomials[parent], x[variable], out=monomials[target])
            out[start:stop] = monomials.T @ transposed
        return out

    def response(self, frequencies: np.ndarray) -> np.ndarray:
        frequencies = np.asarray(frequencies, dtype=float)
        if frequencies.ndim == 2:
            return self.response_at(frequencies)
        m = frequencies.size
        if m > FEW_FREQUENCIES:  # a sweep: per-sample polynomials, then Horner (no wide GEMM)
            return self.response_at(np.broadcast_to(frequencies, (self.n, m)))
        values = self._weighted(self.evaluator.coefficients_at(frequencies))  # (n, 4m)
        numerator = values[:, :m] + 1j * values[:, m:2 * m]
        denominator = values[:, 2 * m:3 * m] + 1j * values[:, 3 * m:]
        return numerator / denominator

    def magnitude_db(self, frequencies: np.ndarray) -> np.ndarray:
        """``20 log10 |H|`` at shared frequencies, ``(n, m)``, without complex temporaries."""
        frequencies = np.asarray(frequencies, dtype=float)
        m = frequencies.size
        if m > FEW_FREQUENCIES:
            with np.errstate(divide="ignore"):
                return 20.0 * np.log10(np.abs(self.response(frequencies)))
        values = self._weighted(self.evaluator.coefficients_at(frequencies))
        np.square(values, out=values)
        numerator = values[:, :m] + values[:, m:2 * m]
        denominator = values[:, 2 * m:3 * m] + values[:, 3 * m:]
        numerator /= denominator
        with np.errstate(divide="ignore"):
            return 10.0 * np.log10(numerator)

    def polynomials(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-sample coefficients of N and D in powers of ``s/s0``: ``(n, dN+1)``, ``(n, dD+1)``."""
        if self._polynomials is None:
            numerator = self.evaluator.numerator.T  # (dN+1, T)
            denominator = self.evaluator.denominator.T  # real: G, C and s0 are real
            rows = numerator.shape[0]
            if np.iscomplexobj(numerator):
                both = self._weighted(np.concatenate([numerator.real, numerator.imag, denominator]))
                num, den = both[:, :rows] + 1j * both[:, rows:2 * rows], both[:, 2 * rows:]
            else:
                both = self._weighted(np.concatenate([numerator, denominator]))
                num, den = both[:, :rows], both[:, rows:]
            self._polynomials = (num, den)
        return self._polynomials

    def response_at(self, frequencies: np.ndarray) -> np.ndarray:
        """Response at per-sample frequencies, shape ``(n, m)``."""
        numerator, denominator = self.polynomials()
        sigma = 1j * 2 * np.pi * np.asarray(frequencies, dtype=float) / self.evaluator.s0
        return _horner(numerator, sigma) / _horner(denominator, sigma)

    def dc_output(self) -> np.ndarray:
        raise AnalysisError("the rational evaluator gives AC responses only")

    def poles(self, count: int | None = None) -> np.ndarray:
        """Roots of D per sample (rad/s), shape ``(n, degree)``."""
        _numerator, denominator = self.polynomials()
        degree = denominator.shape[1] - 1
        if degree == 0:
            return np.zeros((self.n, 0), dtype=complex)
        lead = denominator[:, -1:]
        companion = np.zeros((self.n, degree, degree))
        companion[:, 0, :] = -denominator[:, -2::-1] / lead
        if degree > 1:
            companion[:, np.arange(1, degree), np.arange(degree - 1)] = 1.0
        roots = np.linalg.eigvals(companion) * self.evaluator.s0
        order = np.argsort(np.abs(roots), axis=-1)
        roots = np.take_along_axis(roots, order, axis=-1)
        return roots if count is None else roots[:, :count]


def _horner(coefficients: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """sum_j coefficients[:, j] sigma^j for sigma of shape (n, m)."""
    result = np.zeros(sigma.shape, dtype=complex) + coefficients[:, -1:]
    for j in range(coefficients.shape[1] - 2, -1, -1):
        result = result * sigma + coefficients[:, j:j + 1]
    return result


def _mobius(values: np.ndarray, bits: int) -> np.ndarray:
    """Coefficients of the multilinear polynomial with the given values at the 0/1 corners."""
    values = np.array(values, dtype=values.dtype)
    for bit in range(bits):
        view = values.reshape(-1, 2, 1 << bit)
        view[:, 1, :] -= view[:, 0, :]
    return values


def _rank_one(matrix: np.ndarray) -> bool:
    if not matrix.any():
        return True
    singular = np.linalg.svd(matrix, compute_uv=False)
    return bool(singular[1] <= 1e-12 * singular[0]) if singular.size > 1 else True


class _NotRational(Exception):
    pass


def _build_rational(circuit: Any, resolved: ResolvedTolerances, *, node: str, reference: str | None,
                    source: str | None, ideal_opamps: bool, max_variables: int,
                    prune: float, gains: Sequence[str] = (),
                    overrides: Mapping[str, Mapping[str, Any]] | None = None) -> RationalEvaluator:
    """The rational model; ``gains``: op-amps whose small-signal gain is one more variable each.

    A gain variable ``x`` scales an op-amp's ``a0`` and ``gbw`` together (its input-stage
    transconductance at the sample's bias, output clamp inactive): ``x a0`` enters ``G``
    through one row, and the pole capacitance ``a0 / (2 pi gbw)`` stays fixed.  Its column
    follows the toleranced ones in the factors.
    """
    from circuitlab.analysis.linear import prepare

    flat = prepare(circuit, ideal_opamps=ideal_opamps)
    if overrides is None:
        overrides = nominal_linearization(flat.circuit, node=node, reference=reference, source=source) or {}
    overrides = dict(overrides)
    gain_index = {key.lower(): resolved.size + i for i, key in enumerate(gains)}
    system = assemble(flat, overrides or None)
    if system.internal_nodes:
        # a device's internal node behind a small series resistance (the slip stage's 1N4148,
        # RS = 0.568 ohm) spreads the coefficients: pruned at 1e-12 the model validated at
        # 10 kHz is 5e-8 off at 1 kHz, at 1e-15 3.5e-11
        prune = min(prune, 1e-15)
    b = _excitation(system, source)
    c = system.pad(output_vector(flat, node, reference))
    size = system.size
    tolerance_index = {path.lower(): j for j, path in enumerate(resolved.paths)}
    deltas_g: list[np.ndarray] = []
    deltas_c: list[np.ndarray] = []
    inverse: list[bool] = []
    fixed_c: list[np.ndarray] = []
    order: list[int] = []  # flat position of each toleranced variable in resolved order
    variable_of: dict[int, int] = {}
    for flat_element in flat.elements:
        key = flat_element.path.lower()
        if key in tolerance_index:
            element = flat_element.element
            if not (registry.is_passive(element) or registry.is_a(element, registry.CONTROLLED_SOURCE)):
                raise _NotRational(f"{flat_element.path} ({element.kind}) is not a rank-one stamp")
            field_name = element.primary_field
            nominal = float(flat_element.values[field_name])
            is_resistor = registry.is_a(element, registry.RESISTOR)

            def stamp_at(x: float, flat_element=flat_element, field_name=field_name,
                         nominal=nominal, is_resistor=is_resistor):
                value = (nominal / x if x != 0 else math.inf) if is_resistor else nominal * x
                return _element_stamp(flat, flat_element, {**flat_element.values, field_name: value},
                                      system)

            g0, c0 = stamp_at(0.0)
            g1, c1 = stamp_at(1.0)
            g2, c2 = stamp_at(2.0)
            dg, dc = g1 - g0, c1 - c0
            if not (np.allclose(g2 - g0, 2 * dg, rtol=1e-12, atol=0)
                    and np.allclose(c2 - c0, 2 * dc, rtol=1e-12, atol=0)):
                raise _NotRational(f"{flat_element.path}: stamp is not affine in its value")
            if dg.any() and dc.any():
                raise _NotRational(f"{flat_element.path}: value enters both G and C")
            if not (_rank_one(dg) and _rank_one(dc)):
                raise _NotRational(f"{flat_element.path}: stamp is not rank one")
            variable_of[tolerance_index[key]] = len(order)
            order.append(tolerance_index[key])
            deltas_g.append(dg)
            deltas_c.append(dc)
            inverse.append(is_resistor)
        elif key in gain_index:
            values = {**flat_element.values, **overrides.get(key, {})}
            g1, c1 = _element_stamp(flat, flat_element, values, system)
            g2, c2 = _element_stamp(flat, flat_element, {**values, "a0": 2.0 * float(np.asarray(values["a0"])),
                                                          "gbw": 2.0 * float(np.asarray(values["gbw"]))}, system)
            dg = g2 - g1
            if not np.allclose(c2, c1, rtol=1e-12, atol=0) or not _rank_one(dg) or not _rank_one(c1):
                raise _NotRational(f"{flat_element.path}: its gain is not a rank-one stamp")
            variable_of[gain_index[key]] = len(order)
            order.append(gain_index[key])
            deltas_g.append(dg)
            deltas_c.append(np.zeros_like(c1))
            inverse.append(False)
            if c1.any():
                fixed_c.append(c1)
        else:
            values = {**flat_element.values, **overrides.get(key, {})}
            _g, c_part = _element_stamp(flat, flat_element, values, system)
            if c_part.any():
                if not _rank_one(c_part):
                    raise _NotRational(f"{flat_element.path}: capacitive stamp is not rank one")
                fixed_c.append(c_part)
    if len(order) != resolved.size + len(gain_index):
        missing = set(range(resolved.size)) - set(order)
        raise _NotRational(f"toleranced values {[resolved.paths[j] for j in missing]} are not elements")
    k = len(order)
    q = len(fixed_c)
    total = k + q
    if total > max_variables:
        raise _NotRational(f"{total} variables (> {max_variables})")
    s0 = characteristic_frequency(system.G, system.C)
    # variables in resolved order first, then the fixed capacitive stamps
    permutation = [variable_of[j] for j in range(k)]
    dg_all = [deltas_g[i] for i in permutation] + [np.zeros((size, size))] * q
    dc_all = [deltas_c[i] for i in permutation] + fixed_c
    inverse_resolved = np.array([inverse[i] for i in permutation], dtype=bool)
    capacitive = np.array([bool(d.any()) for d in dc_all])
    g_base = system.G - sum(dg_all)
    c_base = system.C - sum(dc_all)
    if np.abs(c_base).max(initial=0.0) > 1e-12 * max(np.abs(system.C).max(initial=0.0), 1e-300):
        raise _NotRational("capacitive stamps are not all accounted for")
    stacked = np.stack([dg + s0 * dcap for dg, dcap in zip(dg_all, dc_all)]).reshape(total, -1)
    corners = ((np.arange(1 << total)[:, None] >> np.arange(total)[None, :]) & 1).astype(float)
    complex_b = bool(np.any(b.imag))
    d_values = np.empty(1 << total)
    n_values = np.empty(1 << total, dtype=complex)
    batch = max(1, 2 ** 20 // max(size * size, 1))
    reference_log = None
    for start in range(0, 1 << total, batch):
        p = corners[start:start + batch]
        matrices = (g_base.reshape(-1) + p @ stacked).reshape(-1, size, size)
        bordered = np.zeros((matrices.shape[0], size + 1, size + 1))
        bordered[:, :size, :size] = matrices
        bordered[:, size, :size] = c
        bordered[:, :size, size] = b.real
        sign_d, log_d = np.linalg.slogdet(matrices)
        sign_n, log_n = np.linalg.slogdet(bordered)
        if complex_b:
            bordered[:, :size, size] = b.imag
            sign_i, log_i = np.linalg.slogdet(bordered)
        if reference_log is None:
            nominal_matrix = (g_base.reshape(-1) + stacked.sum(axis=0)).reshape(size, size)
            reference_log = float(np.linalg.slogdet(nominal_matrix)[1])
            if not np.isfinite(reference_log):
                raise _NotRational("the nominal matrix is singular at s0")
        d_values[start:start + batch] = sign_d * np.exp(log_d - reference_log)
        numerator = -sign_n * np.exp(log_n - reference_log)
        if complex_b:
            numerator = numerator - 1j * sign_i * np.exp(log_i - reference_log)
        n_values[start:start + batch] = numerator
    d_coefficients = _mobius(d_values, total)
    n_coefficients = _mobius(n_values, total)
    if not complex_b:
        n_coefficients = n_coefficients.real
    keep_d = np.abs(d_coefficients) > prune * np.abs(d_coefficients).max()
    keep_n = np.abs(n_coefficients) > prune * np.abs(n_coefficients).max(initial=0.0)
    if not keep_d.any():
        raise _NotRational("the determinant vanishes")
    masks = np.arange(1 << total)
    tolerance_bits = (1 << k) - 1
    capacitive_bits = int(sum(1 << i for i in range(total) if capacitive[i]))
    degree = np.array([bin(int(m) & capacitive_bits).count("1") for m in masks])
    support = sorted(set((masks[keep_d] & tolerance_bits).tolist())
                     | set((masks[keep_n] & tolerance_bits).tolist()))
    # monomials: every needed mask and its chain of parents (mask without its highest bit)
    needed = {0}
    for mask in support:
        while mask and mask not in needed:
            needed.add(mask)
            mask &= ~(1 << (mask.bit_length() - 1))
    monomial_masks = np.array(sorted(needed, key=lambda m: (bin(m).count("1"), m)))
    row_of = {int(m): i for i, m in enumerate(monomial_masks)}
    plan = []
    for mask in monomial_masks[1:]:
        top = int(mask).bit_length() - 1
        plan.append((row_of[int(mask)], row_of[int(mask) & ~(1 << top)], top))
    plan_array = np.array(plan, dtype=np.intp).reshape(-1, 3)

    def table(coefficients: np.ndarray, keep: np.ndarray) -> np.ndarray:
        if not keep.any():
            return np.zeros((monomial_masks.size, 1), dtype=coefficients.dtype)
        top = int(degree[keep].max())
        out = np.zeros((monomial_masks.size, top + 1), dtype=coefficients.dtype)
        for mask in masks[keep]:
            out[row_of[int(mask) & tolerance_bits], degree[mask]] += coefficients[mask]
        return out

    return RationalEvaluator(
        paths=resolved.paths + tuple(f"{key}#gain" for key in gain_index),
        inverse=inverse_resolved,
        s0=s0,
        plan=plan_array,
        monomial_masks=monomial_masks,
        numerator=table(n_coefficients, keep_n),
        denominator=table(d_coefficients, keep_d),
        node=node,
        reference=reference,
        source=source,
    )


# ---------------------------------------------------------------- hybrid
#: a sample keeps the rational model when each small-signal value its output depends on equals,
#: to this (relative), the value the model was built with: a response's normalized sensitivity to
#: an op-amp's A0 or a diode's conductance is at most about 1, so the response moves by less than
#: this, ten times below the rational model's own acceptance (RATIONAL_RTOL).  An op-amp at -1 V
#: output (input 5 uV, tanh slope 1 - 5e-11) stays rational; a follower at 13 V (1 - 9e-9) does not.
HYBRID_RTOL = 1e-10
#: the gain variables are validated over [this, 1] (1 - tanh^2 = 0.9: an input of 0.33 Vlin,
#: about 0.2 V for a TL074, far beyond any stage in its linear region); below, MNA
HYBRID_GAIN_FLOOR = 0.9


@dataclass(frozen=True)
class HybridEvaluator:
    """Per-sample bias at rational-model speed: MNA only for the samples the model cannot represent.

    Every batch gets its operating points and small-signal values at once
    (:mod:`circuitlab.tolerance.batched_bias`).  The rational model carries one
    more variable per op-amp in its linear region (``gains``: its small-signal
    gain relative to ``A0``, i.e. the input stage's ``1 - tanh^2`` at the sample's
    bias), so those samples are exact whatever their bias.  A sample goes to
    batched MNA solves at its own values when an op-amp's output clamp is active
    (the pole capacitance ``a0 / (2 pi gbw)`` then moves) or when another value its
    output depends on (``assumed``: a diode, an op-amp clipped at nominal) differs
    from the model's by more than :data:`HYBRID_RTOL`.
    """

    rational: RationalEvaluator
    mna: MnaEvaluator
    assumed: Mapping[str, Mapping[str, float]]
    gains: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    method: str = field(default="rational+mna", init=False)

    @property
    def paths(self) -> tuple[str, ...]:
        """Toleranced element paths (the factor columns)."""
        return self.mna.resolved.paths

    @property
    def terms(self) -> int:
        """Monomials of the rational model (for memory estimates)."""
        return self.rational.terms

    def bind(self, factors: np.ndarray, extra_values: Mapping[str, Any] | None = None) -> Any:
        """The batch of ``factors`` (shape ``(n, k)``)."""
        if extra_values:
            return self.mna.bind(factors, extra_values)
        factors = np.asarray(factors, dtype=float)
        values = self.mna.sample_overrides(factors, None, None)
        moved = np.zeros(factors.shape[0], dtype=bool)
        for key, fields in self.assumed.items():
            for name, value in fields.items():
                own = np.asarray(values[key][name], dtype=float)
                moved |= np.abs(own - value) > HYBRID_RTOL * abs(value)
        columns = [factors]
        for key, (a0, gbw) in self.gains.items():
            own_a0 = np.asarray(values[key]["a0"], dtype=float)
            own_gbw = np.asarray(values[key]["gbw"], dtype=float)
            # the clamp conducts: a0 / gbw (the pole capacitance) moves, the model cannot follow
            moved |= np.abs(own_a0 / own_gbw * (gbw / a0) - 1.0) > 1e-12
            gain = own_a0 / a0
            moved |= gain < HYBRID_GAIN_FLOOR  # outside the range the model was validated over
            columns.append(gain[:, None])
        augmented = np.concatenate(columns, axis=1) if len(columns) > 1 else factors
        if not moved.any():
            return self.rational.bind(augmented)
        if moved.all():
            return self.mna.bind(factors)
        return _BoundHybrid(self.rational.bind(augmented), self.mna.bind(factors[moved]), np.flatnonzero(moved))

    def nominal(self) -> Any:
        """The nominal circuit as a batch of one."""
        return self.bind(np.ones((1, len(self.paths))))


class _BoundHybrid:
    """Rational responses with the rows of the moved samples replaced by their MNA responses."""

    def __init__(self, rational: Any, mna: Any, rows: np.ndarray) -> None:
        self.rational, self.mna, self.rows = rational, mna, rows
        self.n = rational.n

    def response(self, frequencies: np.ndarray) -> np.ndarray:
        frequencies = np.asarray(frequencies, dtype=float)
        out = np.array(self.rational.response(frequencies))
        out[self.rows] = self.mna.response(frequencies if frequencies.ndim == 1 else frequencies[self.rows])
        return out

    def response_at(self, frequencies: np.ndarray) -> np.ndarray:
        frequencies = np.asarray(frequencies, dtype=float)
        out = np.array(self.rational.response_at(frequencies))
        out[self.rows] = self.mna.response_at(frequencies[self.rows])
        return out

    def magnitude_db(self, frequencies: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore"):
            return 20.0 * np.log10(np.abs(self.response(frequencies)))

    def dc_output(self) -> np.ndarray:
        raise AnalysisError("the rational evaluator gives AC responses only")

    def poles(self, count: int | None = None) -> np.ndarray:
        out = np.array(self.rational.poles(count))
        out[self.rows] = self.mna.poles(out.shape[1])
        return out


def _hybrid(circuit: Any, resolved: ResolvedTolerances, mna: MnaEvaluator, *, node: str, reference: str | None,
            source: str | None, ideal_opamps: bool, max_variables: int,
            frequencies: Sequence[float]) -> HybridEvaluator | None:
    """The rational model with a gain variable per linear-region op-amp, or None when it does not validate."""
    import warnings

    from circuitlab.analysis.linear import prepare
    from circuitlab.analysis.small_signal import linearize, nonlinear_elements

    flat = prepare(circuit, ideal_opamps=ideal_opamps)
    everything = {key.lower(): dict(value) for key, value in linearize(flat).items()}
    with warnings.catch_warnings():  # the once-only linearization is checked per sample here
        warnings.simplefilter("ignore")
        built_with = nominal_linearization(flat.circuit, node=node, reference=reference, source=source) or {}
    elements = {f.path.lower(): f for f in nonlinear_elements(flat)}
    assumed: dict[str, dict[str, float]] = {}
    gains: dict[str, tuple[float, float]] = {}
    for key in _influential(flat, everything, node, reference, source):
        if key in built_with:  # a diode, or an op-amp clipped at nominal: its nominal values
            assumed[key] = {name: float(value) for name, value in built_with[key].items()}
        else:  # a limited op-amp in its linear region: its own A0 and GBW times a gain variable
            gains[key] = tuple(float(np.asarray(elements[key].values[name])) for name in ("a0", "gbw"))
    factors = _validation_factors(resolved)
    rng = np.random.default_rng(11)
    scales = np.vstack([np.ones((factors.shape[0], len(gains))),
                        rng.uniform(HYBRID_GAIN_FLOOR, 1.0, (factors.shape[0], len(gains)))])
    factors = np.vstack([factors, factors])
    with warnings.catch_warnings():  # its own once-only linearization is replaced just below
        warnings.simplefilter("ignore")
        reference_mna = MnaEvaluator(circuit, resolved, node, reference, source, ideal_opamps)
    overrides = {key: dict(value) for key, value in built_with.items()}
    for j, (key, (a0, gbw)) in enumerate(gains.items()):
        overrides[key] = {"a0": a0 * scales[:, j], "gbw": gbw * scales[:, j]}
    object.__setattr__(reference_mna, "overrides", overrides)
    grid = np.asarray(frequencies, dtype=float)
    exact = reference_mna.bind(factors).response(grid)
    floor = 1e-12 * np.abs(exact).max(axis=-1, keepdims=True)
    for prune in (1e-12, 1e-15):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                candidate = _build_rational(circuit, resolved, node=node, reference=reference, source=source,
                                            ideal_opamps=ideal_opamps, max_variables=max_variables, prune=prune,
                                            gains=tuple(gains), overrides=built_with)
        except _NotRational:
            return None
        approximate = candidate.bind(np.hstack([factors, scales])).response(grid)
        error = float(np.max(np.abs(approximate - exact) / np.maximum(np.abs(exact), floor)))
        if error <= RATIONAL_RTOL:
            return HybridEvaluator(candidate, mna, assumed, gains)
    return None


#: smallest factor ``value / nominal`` of a resistor, capacitor or inductor in the validation samples
VALIDATION_MIN_FACTOR = 0.05


def _validation_factors(resolved: ResolvedTolerances) -> np.ndarray:
    """Nominal, the tolerance-box corners and random points around them.

    A resistor, capacitor or inductor whose band reaches ``<= 0`` (a wide
    Gaussian, sampled with redraws) is validated down to
    :data:`VALIDATION_MIN_FACTOR` of its nominal, not at a value the samples
    never take (which the netlist checks would reject as non-physical).
    """
    low, high = resolved.bounds()
    positive = np.array([letter in "RCL" and value > 0
                         for letter, value in zip(resolved.letters, resolved.nominal)], dtype=bool)
    low = np.where(positive, np.maximum(low, VALIDATION_MIN_FACTOR), low)
    rng = np.random.default_rng(7)
    k = resolved.size
    spread_low = np.minimum(low, 0.9)
    spread_high = np.maximum(high, 1.1)
    random = spread_low + (spread_high - spread_low) * rng.random((12, k))
    return np.vstack([np.ones(k), low, high, np.where(np.arange(k) % 2, low, high), random])


def validate(candidate: RationalEvaluator, reference: MnaEvaluator, frequencies: Sequence[float],
             resolved: ResolvedTolerances) -> float:
    """Largest relative deviation of ``candidate`` from ``reference`` on test samples."""
    factors = _validation_factors(resolved)
    frequencies = np.asarray(frequencies, dtype=float)
    exact = reference.bind(factors).response(frequencies)
    approximate = candidate.bind(factors).response(frequencies)
    scale = np.abs(exact)
    floor = 1e-12 * scale.max(axis=-1, keepdims=True)
    return float(np.max(np.abs(approximate - exact) / np.maximum(scale, floor)))


def build_evaluator(
    circuit: Any,
    resolved: ResolvedTolerances,
    *,
    node: str,
    reference: str | None = None,
    source: str | None = None,
    method: str = "auto",
    frequencies: Sequence[float] = (),
    ideal_opamps: bool = False,
    max_variables: int = 16,
    bias: str = "auto",
) -> MnaEvaluator | RationalEvaluator | HybridEvaluator | AutoBiasEvaluator:
    """The fastest evaluator that is accurate for ``circuit`` at ``frequencies``.

    Parameters
    ----------
    circuit
        The circuit (nominal values).
    resolved
        Its tolerances (:class:`~circuitlab.tolerance.sampling.ResolvedTolerances`):
        the columns of the factor arrays the evaluator is bound to.
    node, reference
        Output ``V(node) - V(reference)`` (reference default ground).
    source
        Excite only this source (default the netlist's AC sources).
    method
        ``"auto"`` (rational if it validates, else MNA), ``"rational"``
        (error if it cannot be built or validated) or ``"mna"``.
    frequencies
        Frequencies (Hz) at which the rational model is validated.
    ideal_opamps
        Replace every op-amp by an ideal one.
    max_variables
        Largest number of toleranced values the rational model is built for;
        with more, ``"auto"`` falls back to MNA.
    bias
        ``"auto"`` (default): exact for every sample; the samples a batched check proves
        to keep the nominal small-signal values take the nominal path, the others their
        own operating point (:class:`AutoBiasEvaluator`).  ``"nominal"``: diodes and
        limited op-amps take their small-signal values at the nominal operating point
        (:func:`nominal_linearization`), wrong for a sample whose bias moved (a stage
        that clips); ``"per_sample"``: every sample at its own operating point, solved
        for the whole batch at once (:mod:`circuitlab.tolerance.batched_bias`).

    Returns
    -------
    MnaEvaluator, RationalEvaluator, HybridEvaluator or AutoBiasEvaluator
    """
    if method not in ("auto", "rational", "mna"):
        raise AnalysisError(f"unknown evaluation method {method!r} (use auto, rational or mna)")
    if bias not in BIAS_MODES:
        raise AnalysisError(f"unknown bias {bias!r} (use {', '.join(BIAS_MODES)})")
    settings = dict(node=node, reference=reference, source=source, method=method, frequencies=frequencies,
                    ideal_opamps=ideal_opamps, max_variables=max_variables)
    if bias == "auto":
        return _auto_bias(circuit, resolved, settings)
    mna = MnaEvaluator(circuit, resolved, node, reference, source, ideal_opamps, bias)
    if mna.per_sample_bias and method == "rational":
        raise AnalysisError("the rational evaluator uses one linearization for every sample: "
                            "bias='per_sample' needs method='auto' or 'mna'")
    frequencies = list(frequencies) or list(np.logspace(0, 6, 13))
    if mna.per_sample_bias and method == "auto" and mna.bias_model is not None:
        hybrid = _hybrid(circuit, resolved, mna, node=node, reference=reference, source=source,
                         ideal_opamps=ideal_opamps, max_variables=max_variables, frequencies=frequencies)
        if hybrid is not None:
            return hybrid
    if method == "mna" or mna.per_sample_bias:
        _check_conditioning(mna.nominal().G[0], "DC")
        return mna
    reason = ""
    for prune in (1e-12, 1e-15):
        try:
            candidate = _build_rational(circuit, resolved, node=node, reference=reference,
                                        source=source, ideal_opamps=ideal_opamps,
                                        max_variables=max_variables, prune=prune)
        except _NotRational as error:
            reason = str(error)
            break
        error = validate(candidate, mna, frequencies, resolved)
        if error <= RATIONAL_RTOL:
            return candidate
        reason = f"rational model deviates by {error:.2g} from MNA"
    if method == "rational":
        raise AnalysisError(f"the rational evaluator cannot be used: {reason}")
    return mna


# ------------------------------------------------------------ bias="auto"
def _nominal_path_values(circuit: Any, *, node: str, reference: str | None, source: str | None,
                         ideal_opamps: bool) -> dict[str, dict[str, float]]:
    """The small-signal values the nominal path gives each device the output depends on.

    Its nominal linearization (:func:`nominal_linearization`: a diode, an op-amp clipped at
    nominal), or, for a limited op-amp in its linear region, its own A0 and GBW.  A value the
    element does not have is NaN (no sample can then keep the nominal path).
    """
    import warnings

    from circuitlab.analysis.linear import prepare
    from circuitlab.analysis.small_signal import linearize

    flat = prepare(circuit, ideal_opamps=ideal_opamps)
    linearized = {key.lower(): dict(value) for key, value in linearize(flat).items()}
    with warnings.catch_warnings():  # checked per sample by the caller
        warnings.simplefilter("ignore")
        overrides = nominal_linearization(flat.circuit, node=node, reference=reference, source=source) or {}
    elements = {f.path.lower(): f for f in flat.elements}
    values: dict[str, dict[str, float]] = {}
    for key in _influential(flat, linearized, node, reference, source):
        if key in overrides:
            values[key] = {name: float(value) for name, value in overrides[key].items()}
        else:
            own = elements[key].values
            values[key] = {name: float(np.asarray(own[name])) if name in own else math.nan
                           for name in linearized[key]}
    return values


def _auto_bias(circuit: Any, resolved: ResolvedTolerances, settings: Mapping[str, Any]) -> Any:
    """The evaluator of ``bias="auto"``: the nominal path where it is proved exact, per sample elsewhere."""
    import warnings

    from circuitlab.tolerance.batched_bias import NotAffine, bias_model

    with warnings.catch_warnings():  # the once-only linearization is checked per sample here
        warnings.simplefilter("ignore")
        nominal = build_evaluator(circuit, resolved, bias="nominal", **settings)
    if circuit.flatten().is_linear:
        return nominal
    if settings["ideal_opamps"]:
        from circuitlab.analysis.linear import ideal_opamp_circuit

        circuit = ideal_opamp_circuit(circuit)
        if circuit.flatten().is_linear:
            return nominal
    values = _nominal_path_values(circuit, node=settings["node"], reference=settings["reference"],
                                  source=settings["source"], ideal_opamps=False)
    if not values:  # the output depends on no device's small-signal values
        return nominal
    try:
        model = bias_model(circuit, resolved)
    except NotAffine:  # no batched check: every sample at its own operating point
        return build_evaluator(circuit, resolved, bias="per_sample", **{**settings, "ideal_opamps": False})
    return AutoBiasEvaluator(nominal, circuit, resolved, {**settings, "ideal_opamps": False}, model, values)


@dataclass(frozen=True)
class AutoBiasEvaluator:
    """``bias="auto"``: the nominal path for the samples proved to keep it, the per-sample path for the rest.

    A batch is checked at once (:func:`~circuitlab.tolerance.batched_bias.nominal_is_exact`:
    an a-priori bound on each sample's operating point from the residual of the affine DC model
    at the nominal one, no solve; two batched Newton steps from the nominal operating point for
    the samples it cannot decide; the small-signal values of every device the output depends on
    must equal ``values``, the nominal path's, to
    :data:`~circuitlab.tolerance.batched_bias.EXACT_RTOL`).  Those samples are evaluated by
    ``nominal`` (the rational model or MNA with the nominal linearization); the others by the
    ``bias="per_sample"`` evaluator, built on first need.  :meth:`bias_paths` counts them.
    """

    nominal_evaluator: Any
    circuit: Any
    resolved: ResolvedTolerances
    settings: Mapping[str, Any]
    model: Any
    values: Mapping[str, Mapping[str, float]]
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def method(self) -> str:
        """The nominal path's evaluator (``rational`` or ``mna``)."""
        return self.nominal_evaluator.method

    @property
    def paths(self) -> tuple[str, ...]:
        """Toleranced element paths (the factor columns)."""
        return self.resolved.paths

    @property
    def terms(self) -> int:
        """Monomials of the nominal path's rational model (0 for MNA; memory estimates)."""
        return getattr(self.nominal_evaluator, "terms", 0)

    def exact_rows(self, factors: np.ndarray) -> np.ndarray:
        """Which samples keep the nominal linearization exactly, ``(n,)`` (the last batches are remembered)."""
        from circuitlab.tolerance.batched_bias import nominal_is_exact

        factors = np.asarray(factors, dtype=float)
        # a metric binds a block and parts of it, and the run then counts the block's split: the
        # last few batches, found by value (a comparison, cheaper than hashing the bytes)
        remembered = self._cache.setdefault("rows", [])
        for seen, rows in remembered:
            if seen.shape == factors.shape and np.array_equal(seen, factors):
                return rows
        rows = nominal_is_exact(self.model, factors, self.values) if factors.shape[0] else \
            np.zeros(0, dtype=bool)
        remembered.append((np.array(factors), rows))
        if len(remembered) > 4:
            remembered.pop(0)
        return rows

    def bias_paths(self, factors: np.ndarray) -> tuple[int, int]:
        """``(samples on the nominal path, samples at their own operating point)`` of a batch."""
        rows = self.exact_rows(factors)
        exact = int(rows.sum())
        return exact, int(rows.size - exact)

    def per_sample_evaluator(self) -> Any:
        """The ``bias="per_sample"`` evaluator (built once, on first need)."""
        if "per_sample" not in self._cache:
            # the rational model alone cannot follow a moved bias: the per-sample path needs "auto"
            settings = {**self.settings, "method": "auto" if self.settings["method"] == "rational"
                        else self.settings["method"]}
            self._cache["per_sample"] = build_evaluator(self.circuit, self.resolved, bias="per_sample",
                                                        **settings)
        return self._cache["per_sample"]

    def bind(self, factors: np.ndarray, extra_values: Mapping[str, Any] | None = None) -> Any:
        """The batch of ``factors`` (shape ``(n, k)``)."""
        factors = np.asarray(factors, dtype=float)
        if extra_values:  # DC metrics: the nonlinear DC solver answers every sample itself
            return self.nominal_evaluator.bind(factors, extra_values)
        return _BoundAuto(self, factors)

    def _split(self, factors: np.ndarray) -> Any:
        """The batch bound to the nominal path, the per-sample path or both (by rows)."""
        rows = self.exact_rows(factors)
        if rows.all():
            return self.nominal_evaluator.bind(factors)
        if not rows.any():
            return self.per_sample_evaluator().bind(factors)
        return _BoundRows(factors.shape[0], (
            (np.flatnonzero(rows), self.nominal_evaluator.bind(factors[rows])),
            (np.flatnonzero(~rows), self.per_sample_evaluator().bind(factors[~rows]))))

    def nominal(self) -> Any:
        """The nominal circuit as a batch of one."""
        return self.bind(np.ones((1, self.resolved.size)))


class _BoundAuto:
    """A ``bias="auto"`` batch: small-signal responses split by bias, DC outputs from the nonlinear solver."""

    def __init__(self, evaluator: AutoBiasEvaluator, factors: np.ndarray) -> None:
        self.evaluator, self.factors = evaluator, factors
        self.n = factors.shape[0]
        self._bound: Any = None

    @property
    def bound(self) -> Any:
        if self._bound is None:
            self._bound = self.evaluator._split(self.factors)
        return self._bound

    def response(self, frequencies: np.ndarray) -> np.ndarray:
        return self.bound.response(frequencies)

    def response_at(self, frequencies: np.ndarray) -> np.ndarray:
        return self.bound.response_at(frequencies)

    def magnitude_db(self, frequencies: np.ndarray) -> np.ndarray:
        return self.bound.magnitude_db(frequencies)

    def poles(self, count: int | None = None) -> np.ndarray:
        return self.bound.poles(count)

    def dc_output(self) -> np.ndarray:
        # the DC answer does not use the small-signal values: the nominal path's MNA solves it,
        # with the nonlinear solver for every sample the linear solve cannot answer
        return self.evaluator.nominal_evaluator.bind(self.factors).dc_output()


class _BoundRows:
    """A batch evaluated in parts (``(rows, bound)`` pairs), reassembled in sample order."""

    def __init__(self, n: int, parts: Sequence[tuple[np.ndarray, Any]]) -> None:
        self.n = n
        self.parts = parts

    def _gather(self, call: Any, per_sample: np.ndarray | None = None) -> np.ndarray:
        results = [(rows, np.asarray(call(bound, None if per_sample is None else per_sample[rows])))
                   for rows, bound in self.parts]
        first = results[0][1]
        out = np.empty((self.n,) + first.shape[1:], dtype=np.result_type(*(r for _, r in results)))
        for rows, result in results:
            out[rows] = result
        return out

    def response(self, frequencies: np.ndarray) -> np.ndarray:
        frequencies = np.asarray(frequencies, dtype=float)
        if frequencies.ndim == 1:
            return self._gather(lambda bound, _f: bound.response(frequencies))
        return self._gather(lambda bound, f: bound.response(f), frequencies)

    def response_at(self, frequencies: np.ndarray) -> np.ndarray:
        return self._gather(lambda bound, f: bound.response_at(f), np.asarray(frequencies, dtype=float))

    def magnitude_db(self, frequencies: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore"):
            return 20.0 * np.log10(np.abs(self.response(frequencies)))

    def dc_output(self) -> np.ndarray:
        return self._gather(lambda bound, _f: bound.dc_output())

    def poles(self, count: int | None = None) -> np.ndarray:
        rows, bound = self.parts[0]
        first = np.asarray(bound.poles(count))
        count = first.shape[1]
        return self._gather(lambda bound, _f: bound.poles(count))
