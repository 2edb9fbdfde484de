"""Grating pitch from the wrapped phases of three tactile units (thesis §3.5, eq. 3.1-3.9).

:func:`estimate_pitch` enumerates the unknown integers ``k, m`` of eq. 3.9 over the a-priori
bounds, scores each pair by the least-squares line fit of the unwrapped phases against the unit
positions (residual in rad) and returns the first allowed pair in ``k`` order ("the first allowed
solution", §3.5).  Batch axes come first.  The method, its sign convention (eq. 3.7-3.9 as
printed) and the uniqueness argument: docs/pitch.md, "Method".
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from circuitlab.budgets import require_memory
from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError, warn_numerical

__all__ = ["PhaseNoise", "PitchEstimate", "estimate_pitch", "phases_from_pitch", "alias_limit",
           "noise_sigmas", "inconsistency_direction"]

TWO_PI = 2.0 * math.pi
_WORKING_ARRAYS = 14  # float64 arrays of shape (triples, candidates) alive at once in the search


@dataclass(frozen=True)
class PhaseNoise:
    """What perturbs the measured phases, as the estimator's a-priori knowledge of the noise.

    The standard deviations of the two measured phase differences follow from it by
    linearising eq. 3.2 at a candidate pitch (:meth:`difference_covariance`); the estimator
    accepts a candidate whose consistency residual and bounds lie within ``z`` of them.

    Attributes
    ----------
    pitch_sigma
        Standard deviation of an additive error on the pitch entering each phase difference, m
        (thesis §3.5: "measurement errors in Δp").
    pitch_relative
        Standard deviation of the pitch error as a fraction of the pitch.
    spacing_relative
        Standard deviation of the error on each spacing ``ΔX_ij`` as a fraction of it
        ("and/or ΔX_ij", §3.5).
    phase_sigma
        Standard deviation of an independent error on each unit's phase, rad.
    pitch_shared
        The two phase differences see the *same* pitch error (one noisy ``Δp`` for the whole
        array); the phases then stay exactly consistent with a shifted pitch.
    """

    pitch_sigma: float = 0.0
    pitch_relative: float = 0.0
    spacing_relative: float = 0.0
    phase_sigma: float = 0.0
    pitch_shared: bool = False

    def __post_init__(self) -> None:
        for name in ("pitch_sigma", "pitch_relative", "spacing_relative", "phase_sigma"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise AnalysisError(f"noise {name} must be finite and >= 0, got {value!r}")

    def difference_covariance(self, dp: Any, dx12: float, dx23: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(var12, var23, cov)`` of the phase differences ``φ1 − φ2``, ``φ2 − φ3``, rad², shaped like ``dp``.

        Parameters
        ----------
        dp
            Pitch at which eq. 3.2 is linearised, m (array).
        dx12, dx23
            Unit spacings, m.
        """
        dp = np.abs(np.asarray(dp, dtype=float))
        with np.errstate(divide="ignore", invalid="ignore"):
            pitch = np.hypot(self.pitch_sigma, self.pitch_relative * dp)
            # d(2π ΔX/Δp) = −2π ΔX δp/Δp²  and  2π δX/Δp
            from_pitch12 = TWO_PI * dx12 * pitch / dp**2
            from_pitch23 = TWO_PI * dx23 * pitch / dp**2
            from_spacing12 = TWO_PI * self.spacing_relative * dx12 / dp
            from_spacing23 = TWO_PI * self.spacing_relative * dx23 / dp
        unit = self.phase_sigma**2
        var12 = from_pitch12**2 + from_spacing12**2 + 2.0 * unit
        var23 = from_pitch23**2 + from_spacing23**2 + 2.0 * unit
        cov = -unit + (from_pitch12 * from_pitch23 if self.pitch_shared else 0.0)
        return var12, var23, np.broadcast_to(cov, var12.shape)

    @property
    def is_zero(self) -> bool:
        """No noise at all (exact data)."""
        return not (self.pitch_sigma or self.pitch_relative or self.spacing_relative or self.phase_sigma)


@dataclass(frozen=True)
class PitchEstimate:
    """Result of :func:`estimate_pitch`; batch axes first, the candidate axis last.

    Attributes
    ----------
    dp
        Recognized pitch, m (NaN where no candidate is allowed), shape ``batch``.
    k, m
        The integers of eq. 3.9 of the recognized solution (0 where ``found`` is False).
    residual
        Consistency residual of the recognized solution, rad: the smallest root-sum-square
        change of the three unit phases that makes eq. 3.9 exact.
    found
        Whether an allowed candidate exists.
    candidate_dp, candidate_k, candidate_m, candidate_residual, candidate_allowed
        Every candidate searched, shape ``batch + (K,)``, in the search order (``k``
        increasing, ``Δp`` decreasing; for ``sign=None`` the positive branch then the
        negative one); ``candidate_allowed`` marks those satisfying eq. 3.9's conditions,
        the bounds and the consistency test.
    dx12, dx23, dp_min, dp_max
        Spacings and a-priori bounds on ``|Δp|``, m.
    sign
        ``+1`` or ``-1`` (sign of ``Δp`` known a priori) or ``None`` (both searched).
    rule
        ``"first"`` or ``"nearest"``.
    """

    dp: np.ndarray
    k: np.ndarray
    m: np.ndarray
    residual: np.ndarray
    found: np.ndarray
    candidate_dp: np.ndarray
    candidate_k: np.ndarray
    candidate_m: np.ndarray
    candidate_residual: np.ndarray
    candidate_allowed: np.ndarray
    dx12: float
    dx23: float
    dp_min: float
    dp_max: float
    sign: int | None
    rule: str

    def solutions(self, index: tuple[int, ...] = ()) -> list[dict[str, float | int]]:
        """The allowed candidates of the triple at batch ``index`` (``()`` for one), in search order.

        One ``{"dp", "k", "m", "residual"}`` dict each (``dp`` in m, residual in rad).
        """
        allowed = self.candidate_allowed[index]
        return [{"dp": float(self.candidate_dp[index][j]), "k": int(self.candidate_k[index][j]),
                 "m": int(self.candidate_m[index][j]), "residual": float(self.candidate_residual[index][j])}
                for j in np.flatnonzero(allowed)]

    def figure(self, index: tuple[int, ...] = (), *, actual: float | None = None, ax: Any = None) -> Any:
        """Fig. 3.14-3.15: the candidates of one triple against ``k``, the allowed and the recognized.

        Parameters
        ----------
        index
            Batch index of the triple.
        actual
            Actual pitch, m, drawn as a line when given.
        ax
            Axes to draw into (default a new figure).
        """
        from circuitlab.figures import new_figure

        if ax is None:
            figure, ax = new_figure(size=(7.0, 4.2))
        else:
            figure = ax.figure
        k = self.candidate_k[index]
        dp = np.abs(self.candidate_dp[index]) * 1e3
        allowed = self.candidate_allowed[index]
        shown = np.isfinite(dp) & (dp > 0) & ~allowed
        ax.plot(k[shown], dp[shown], ".", color="#95a5a6", ms=3, label="other candidates (not allowed)")
        ax.plot(k[allowed], dp[allowed], "o", color="#c0392b", ms=5, label=f"allowed solutions ({allowed.sum()})")
        if self.found[index]:
            ax.plot([self.k[index]], [abs(self.dp[index]) * 1e3], "x", color="#2e86c1", ms=12, mew=2.5,
                    label=f"recognized |Δp| = {abs(self.dp[index]) * 1e3:.4g} mm")
        if actual is not None:
            ax.axhline(abs(actual) * 1e3, color="#27ae60", lw=1.5, label=f"actual |Δp| = {abs(actual) * 1e3:.4g} mm")
        ax.set_yscale("log")
        ax.set_xlabel("k")
        ax.set_ylabel("|Δp|, mm")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, framealpha=0.85)
        ax.set_title(f"ΔX12 = {self.dx12 * 1e3:.4g} mm, ΔX23 = {self.dx23 * 1e3:.4g} mm, "
                     f"sign {'unknown' if self.sign is None else f'{self.sign:+d}'}", fontsize=9)
        return figure

    def to_dict(self, index: tuple[int, ...] = ()) -> dict[str, Any]:
        """JSON-ready summary of one triple: ``dp`` (m or None), ``k``, ``m``, ``residual``, candidates."""
        found = bool(self.found[index])
        return {
            "dp": float(self.dp[index]) if found else None,
            "k": int(self.k[index]) if found else None,
            "m": int(self.m[index]) if found else None,
            "residual": float(self.residual[index]) if found else None,
            "found": found,
            "sign": self.sign,
            "rule": self.rule,
            "dx12": self.dx12,
            "dx23": self.dx23,
            "dp_min": self.dp_min,
            "dp_max": self.dp_max if math.isfinite(self.dp_max) else None,
            "solutions": self.solutions(index),
        }


def phases_from_pitch(dp: Any, dx12: float, dx23: float, *, phase0: Any = 0.0) -> np.ndarray:
    """Wrapped phases of three units seeing a grating of pitch ``dp`` (eq. 3.1-3.4).

    With the convention of eq. 3.7-3.9, ``φ1 − φ2 = 2π ΔX12/Δp`` and
    ``φ2 − φ3 = 2π ΔX23/Δp`` before wrapping; a negative ``dp`` is the grating moving the
    other way.

    Parameters
    ----------
    dp
        Pitch, m (array, non-zero).
    dx12, dx23
        Spacings, m.
    phase0
        Unwrapped phase of unit 1, rad (broadcast with ``dp``); it is the arbitrary time origin
        of eq. 3.6 (``h``).

    Returns
    -------
    numpy.ndarray
        Phases in ``[0, 2π)``, shape ``broadcast(dp, phase0) + (3,)``.

    Examples
    --------
    >>> import numpy as np
    >>> np.round(phases_from_pitch(3e-3, 2.3e-3, 2.3e-3), 6)   # 2π·2.3/3 = 4.817109 rad per unit
    array([0.      , 1.466077, 2.932153])
    """
    dp = np.asarray(dp, dtype=float)
    phase0 = np.asarray(phase0, dtype=float)
    phi1 = np.broadcast_to(phase0, np.broadcast_shapes(dp.shape, phase0.shape))
    phi2 = phi1 - TWO_PI * dx12 / dp
    phi3 = phi2 - TWO_PI * dx23 / dp
    return np.mod(np.stack([phi1, phi2, phi3], axis=-1), TWO_PI)


def alias_limit(dx12: float, dx23: float, dp_max: float, order: int = 1) -> float:
    """Largest actual pitch for which the candidate ``order`` steps of ``k`` before the true one lies below ``dp_max``.

    For exact phases that candidate has ``k − order`` and the ``m`` row 2 then prefers,
    ``m + round(order·ΔX23/ΔX12)``; both unwrapped differences drop by whole cycles, so its
    least-squares ``1/Δp`` is ``1/Δp − shift`` with a shift fixed by the geometry (between
    ``1/ΔX23`` and ``1/ΔX12`` for ``order = 1`` when the spacings are close).  It exists within
    the bounds only when ``Δp ≤ 1/(1/dp_max + shift)``: above this pitch no larger-pitch alias
    of that order can be recognized, whatever the noise (up to the noise on the bounds).

    Parameters
    ----------
    dx12, dx23
        Spacings, m.
    dp_max
        Upper a-priori bound of the pitch, m.
    order
        How many steps of ``k`` before the true candidate (>= 1).

    Returns
    -------
    float
        Pitch in m.

    Examples
    --------
    >>> round(alias_limit(2.3e-3, 2.5e-3, 2.5e-3) * 1e3, 4)   # thesis pair, simulated range up to 2.5 mm
    1.2249
    """
    if int(order) < 1:
        raise AnalysisError(f"the alias order must be >= 1, got {order!r}")
    gain12, gain23, _ = _line_fit(float(dx12), float(dx23))
    shift = gain12 * order + gain23 * round(order * dx23 / dx12)
    return float(1.0 / (1.0 / dp_max + shift))


def _line_fit(dx12: float, dx23: float) -> tuple[float, float, float]:
    """Gains of the least-squares slope and the norm of the inconsistency direction.

    Unwrapped phases ``ψ_i = ψ0 + 2π x_i/Δp`` at positions ``x = (0, −ΔX12, −ΔX12 − ΔX23)``
    (versor from unit 3 to unit 1, §3.5): the fitted ``1/Δp`` is
    ``gain12·c1 + gain23·c2`` with ``c1 = (ψ1 − ψ2)/2π`` and ``c2 = (ψ2 − ψ3)/2π``, and the fit
    residual is the projection of ψ on ``w = (ΔX23, −ΔX12 − ΔX23, ΔX12)``, orthogonal to both
    a common phase and the positions.
    """
    x = np.array([0.0, -dx12, -dx12 - dx23])
    centred = x - x.mean()
    spread = float(np.sum(centred**2))
    w_norm = math.sqrt(dx23**2 + (dx12 + dx23) ** 2 + dx12**2)
    return centred[0] / spread, -centred[2] / spread, w_norm


def inconsistency_direction(dx12: float, dx23: float) -> np.ndarray:
    """Unit vector of phase changes that alters only the consistency residual, shape ``(3,)``.

    Adding ``ε`` times it to the three phases changes every candidate's signed residual by ``ε`` rad
    and leaves the fitted pitch unchanged: it is orthogonal to a common phase and to the unit
    positions ``(0, ΔX12, ΔX12 + ΔX23)``.

    Parameters
    ----------
    dx12, dx23
        Spacings, m.

    Examples
    --------
    >>> w = inconsistency_direction(2.3e-3, 2.5e-3)
    >>> bool(abs(w.sum()) < 1e-15), bool(abs(w @ [0.0, 2.3e-3, 4.8e-3]) < 1e-18), round(float(np.linalg.norm(w)), 12)
    (True, True, 1.0)
    """
    w = np.array([dx23, -(dx12 + dx23), dx12])
    return w / np.linalg.norm(w)


def noise_sigmas(noise: PhaseNoise, dp: Any, dx12: float, dx23: float) -> tuple[np.ndarray, np.ndarray]:
    """Standard deviations of the consistency residual (rad) and of the fitted ``1/Δp`` (1/m).

    Parameters
    ----------
    noise
        The phase noise.
    dp, dx12, dx23
        Pitch at which the noise is linearised, and the spacings, m.

    Returns
    -------
    (sigma_residual, sigma_inverse_pitch)
        Shaped like ``dp``.

    Examples
    --------
    Independent phase noise of σ per unit gives a residual of σ exactly (the residual direction
    is a unit vector), whatever the pitch and spacings:

    >>> round(float(noise_sigmas(PhaseNoise(phase_sigma=0.01), 1e-3, 2.3e-3, 2.5e-3)[0]), 12)
    0.01
    """
    gain12, gain23, w_norm = _line_fit(dx12, dx23)
    var12, var23, cov = noise.difference_covariance(dp, dx12, dx23)
    var_r = (dx23**2 * var12 + dx12**2 * var23 - 2 * dx12 * dx23 * cov) / w_norm**2
    var_u = (gain12**2 * var12 + gain23**2 * var23 + 2 * gain12 * gain23 * cov) / TWO_PI**2
    return np.sqrt(np.maximum(var_r, 0.0)), np.sqrt(np.maximum(var_u, 0.0))


def _check_geometry(dx12: float, dx23: float, dp_min: float, dp_max: float) -> None:
    for name, value in (("dx12", dx12), ("dx23", dx23)):
        if not (math.isfinite(value) and value > 0):
            raise AnalysisError(f"{name} must be a positive finite distance in m, got {value!r}")
    if not (math.isfinite(dp_min) and dp_min > 0):
        raise AnalysisError(f"dp_min must be a positive finite pitch in m, got {dp_min!r}")
    if not (dp_max > dp_min):  # inf allowed: no upper bound
        raise AnalysisError(f"dp_max ({dp_max!r} m) must exceed dp_min ({dp_min!r} m)")


def _search_one_sign(a: np.ndarray, b: np.ndarray, dx12: float, dx23: float, dp_min: float,
                     dp_max: float, noise: PhaseNoise, z: float, tolerance: float):
    """Candidates for ``Δp > 0`` from the wrapped differences ``a, b`` (cycles), shape (N, K)."""
    u_min, u_max = 1.0 / dp_max, 1.0 / dp_min
    gain12, gain23, w_norm = _line_fit(dx12, dx23)

    # widen the k range by the noise at the bounds (the consistency test decides, not the range)
    margin_low = z * float(noise_sigmas(noise, dp_max, dx12, dx23)[1]) if math.isfinite(dp_max) else 0.0
    # capped at the bound itself: a pitch noise that large makes the linearised model meaningless
    margin_high = min(z * float(noise_sigmas(noise, dp_min, dx12, dx23)[1]), u_max)
    u_low, u_high = max(u_min - margin_low, 0.0), u_max + margin_high
    count = int(math.ceil(dx12 * (u_high - u_low))) + 4
    require_memory(8.0 * a.size * count * _WORKING_ARRAYS, "the pitch candidate search")
    k = (np.floor(dx12 * u_low - a) - 1.0)[:, None] + np.arange(count)[None, :]
    c1 = a[:, None] + k                               # (φ̄1 − φ̄2)/2π + k, cycles
    m = np.round(b[:, None] - dx23 * c1 / dx12)       # the m that makes row 2 agree best
    c2 = b[:, None] - m                               # (φ̄2 − φ̄3)/2π − m
    u = gain12 * c1 + gain23 * c2                     # 1/Δp of the least-squares line
    residual = TWO_PI * np.abs(dx23 * c1 - dx12 * c2) / w_norm
    with np.errstate(divide="ignore"):
        dp = 1.0 / u
    sigma_r, sigma_u = noise_sigmas(noise, dp, dx12, dx23)
    accept = np.maximum(z * sigma_r, tolerance)
    allowed = ((c1 > 0) & (c2 > 0) & (u > 0)                       # eq. 3.9's inequalities, Δp > 0
               & (u >= u_min - z * sigma_u) & (u <= u_max + z * sigma_u)   # a-priori bounds
               & (residual <= accept))                             # the two rows agree
    if not noise.is_zero and np.any(allowed & (accept > math.pi * dx12 / w_norm)):
        warn_numerical(f"the accepted phase residual exceeds {math.pi * dx12 / w_norm:.3g} rad, half the "
                       "spacing between m values of one k: the noise is too large for eq. 3.9 to "
                       "separate candidates, so estimates at the smallest pitches are not meaningful")
    return dp, k.astype(np.int64), m.astype(np.int64), residual, allowed


def estimate_pitch(phases: Any, dx12: float, dx23: float, *, dp_min: float, dp_max: float = math.inf,
                   sign: int | None = 1, noise: PhaseNoise | None = None, z: float = 3.0,
                   tolerance: float = 1e-9, rule: str = "first") -> PitchEstimate:
    """Recognize the grating pitch from three wrapped phases (eq. 3.9, "first allowed solution").

    Parameters
    ----------
    phases
        Measured phases of units 1, 2, 3 in rad, shape ``batch + (3,)``; read modulo 2π (eq. 3.4).
    dx12, dx23
        Spacings of units 1-2 and 2-3, m (``ΔX_ij > 0``, §3.5).
    dp_min, dp_max
        A-priori bounds on ``|Δp|``, m (``dp_max`` may be ``inf``: only ``Δp > 0`` is known).
    sign
        Sign of ``Δp`` known a priori (Fig. 3.14-3.15: +1 or -1), or ``None`` to search both
        (§3.5: for an irrational ``ΔX12/ΔX23`` the exact solution is unique even then).
    noise
        The phase noise the estimator assumes (default none: exact data).  A candidate is
        allowed when its residual is within ``z`` standard deviations of the residual noise at
        the candidate's pitch, and its pitch within ``z`` standard deviations of the bounds.
    z
        Width of the acceptance test in standard deviations (3: 0.27 % of true solutions rejected).
    tolerance
        Smallest residual always accepted, rad (round-off of exact data).
    rule
        ``"first"``: the first allowed candidate in eq. 3.9's order (``k`` increasing, the
        largest pitch first), the thesis' rule (§3.5).  ``"nearest"``: the allowed candidate
        of smallest residual (maximum likelihood for white phase noise), ties to the first.

    Raises
    ------
    AnalysisError
        For non-positive spacings or bounds, a phase array whose last axis is not 3, or an
        unknown ``rule`` / ``sign``.

    Examples
    --------
    Fig. 3.15(a): ΔX12 = 2.3 mm, ΔX23 = 2.5 mm, Δp = 0.2 mm.

    >>> phases = phases_from_pitch(0.2e-3, 2.3e-3, 2.5e-3, phase0=1.0)
    >>> result = estimate_pitch(phases, 2.3e-3, 2.5e-3, dp_min=0.05e-3)
    >>> round(float(result.dp) * 1e3, 9), [round(s["dp"] * 1e3, 6) for s in result.solutions()]
    (0.2, [0.2, 0.066667])
    """
    if rule not in ("first", "nearest"):
        raise AnalysisError(f"unknown selection rule {rule!r} (first or nearest)")
    if sign not in (1, -1, None):
        raise AnalysisError(f"sign must be +1, -1 or None, got {sign!r}")
    if not (math.isfinite(z) and z > 0) or not (math.isfinite(tolerance) and tolerance >= 0):
        raise AnalysisError("z must be positive and tolerance >= 0")
    dx12, dx23, dp_min, dp_max = float(dx12), float(dx23), float(dp_min), float(dp_max)
    _check_geometry(dx12, dx23, dp_min, dp_max)
    phases = np.asarray(phases, dtype=float)
    if phases.ndim == 0 or phases.shape[-1] != 3:
        raise AnalysisError(f"phases must have 3 values on the last axis (units 1, 2, 3), got shape {phases.shape}")
    if not np.all(np.isfinite(phases)):
        raise AnalysisError("phases must be finite numbers of radians")
    noise = noise if noise is not None else PhaseNoise()
    batch = phases.shape[:-1]
    wrapped = np.mod(phases.reshape(-1, 3), TWO_PI)
    a = (wrapped[:, 0] - wrapped[:, 1]) / TWO_PI    # eq. 3.5, in cycles
    b = (wrapped[:, 1] - wrapped[:, 2]) / TWO_PI
    branches = []
    for branch_sign in ((1, -1) if sign is None else (sign,)):
        # Δp < 0 is the mirror image: negate the differences, solve for Δp > 0, negate back
        dp, k, m, residual, allowed = _search_one_sign(branch_sign * a, branch_sign * b, dx12, dx23,
                                                       dp_min, dp_max, noise, z, tolerance)
        branches.append((branch_sign * dp, branch_sign * k, branch_sign * m, residual, allowed))
    dp, k, m, residual, allowed = (np.concatenate(parts, axis=1) for parts in zip(*branches))
    if sign is None:  # both branches: the first is the largest |Δp|
        order = np.argsort(-np.abs(np.where(np.isfinite(dp), dp, 0.0)), axis=1, kind="stable")
        dp, k, m, residual, allowed = (np.take_along_axis(q, order, axis=1) for q in (dp, k, m, residual, allowed))
    found = allowed.any(axis=1)
    if rule == "first":
        choice = np.argmax(allowed, axis=1)
    else:
        score = np.where(allowed, np.where(residual <= tolerance, 0.0, residual), np.inf)
        choice = np.argmin(score, axis=1)
    rows = np.arange(a.size)

    def chosen(values: np.ndarray, missing: float) -> np.ndarray:
        return np.where(found, values[rows, choice], missing).reshape(batch)

    def per_candidate(values: np.ndarray) -> np.ndarray:
        return values.reshape(batch + values.shape[1:])

    return PitchEstimate(
        dp=chosen(dp, np.nan), k=chosen(k, 0), m=chosen(m, 0), residual=chosen(residual, np.nan),
        found=found.reshape(batch), candidate_dp=per_candidate(dp), candidate_k=per_candidate(k),
        candidate_m=per_candidate(m), candidate_residual=per_candidate(residual),
        candidate_allowed=per_candidate(allowed),
        dx12=dx12, dx23=dx23, dp_min=dp_min, dp_max=dp_max, sign=sign, rule=rule)
