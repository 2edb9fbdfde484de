"""The discretization methods and :func:`discretize` (Tustin, ZOH, FOH, matched, impulse).

The conventions of each method and the faithfulness rule are described in
:mod:`circuitlab.dsp.discretize`.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from circuitlab.dsp.discretize._common import _format_hz, _readonly
from circuitlab.dsp.discretize.responses import (
    _discrete_response,
    analog_frequency_response,
)
from circuitlab.dsp.discretize.results import DiscreteFilter
from circuitlab.dsp.discretize.state_space import (
    _delta_form,
    _state_space_from_zpk,
    _zpk_from_discrete_ss,
)
from circuitlab.errors import SpecificationError, warn_numerical

__all__ = [
    "METHODS",
    "discretize",
]

METHODS: tuple[str, ...] = ("tustin", "zoh", "foh", "matched", "impulse")

Method = Literal["tustin", "zoh", "foh", "matched", "impulse"]

#: Relative tolerance under which a root is taken to be at ``s = 0``.
_ORIGIN_TOLERANCE = 1e-9


# ---------------------------------------------------------------------------
# input checks
# ---------------------------------------------------------------------------


def _as_roots(values: ArrayLike, name: str) -> NDArray[np.complex128]:
    try:
        roots = np.atleast_1d(np.asarray(values, dtype=complex)).reshape(-1)
    except (TypeError, ValueError):
        raise SpecificationError(f"{name} must be a list of (complex) numbers") from None
    if not np.all(np.isfinite(roots)):
        raise SpecificationError(
            f"{name} must be finite (leave zeros at infinity out: they are implied by "
            "len(poles) > len(zeros))"
        )
    return roots


def _check_conjugate(roots: NDArray[np.complex128], name: str, scale: float) -> NDArray[np.complex128]:
    """Check that complex roots come in conjugate pairs; make real roots exactly real."""
    roots = roots.copy()
    tol = 1e-9 * max(scale, 1.0)
    real = np.abs(roots.imag) <= 1e-12 * np.maximum(np.abs(roots), 1.0)
    roots[real] = roots[real].real
    upper = np.sort_complex(roots[roots.imag > 0])
    lower = np.sort_complex(np.conj(roots[roots.imag < 0]))
    if upper.size != lower.size or (upper.size and np.max(np.abs(upper - lower)) > tol):
        raise SpecificationError(
            f"{name} must be real or come in complex-conjugate pairs (a real system)"
        )
    return roots


def _snap_origin(roots: NDArray[np.complex128], scale: float) -> NDArray[np.complex128]:
    roots = roots.copy()
    roots[np.abs(roots) <= _ORIGIN_TOLERANCE * max(scale, 1e-300)] = 0.0
    return roots


# ---------------------------------------------------------------------------
# the methods
# ---------------------------------------------------------------------------


def _tustin(zeros, poles, gain, fs, prewarp):
    if prewarp is None:
        K = 2.0 * fs
    else:
        w0 = 2 * np.pi * prewarp
        K = w0 / math.tan(w0 / (2 * fs))
    for root in np.concatenate([zeros, poles]):
        if abs(K - root) <= 1e-12 * K:
            raise SpecificationError(
                f"a root at s = {root.real:.6g} rad/s maps to z = infinity under the bilinear "
                "transform; choose another method or sampling rate"
            )
    zd = (K + zeros) / (K - zeros)
    pd = (K + poles) / (K - poles)
    n_inf = poles.size - zeros.size
    zd = np.concatenate([zd, -np.ones(n_inf)])
    k = gain * np.prod(K - zeros) / np.prod(K - poles)
    notes = [f"{n_inf} zero(s) at infinity mapped to z = -1"] if n_inf else []
    if prewarp is not None:
        notes.append(f"pre-warped: exact response at {_format_hz(prewarp)} Hz")
    return zd, pd, float(np.real(k)), notes


def _matched(zeros, poles, gain, fs, gain_frequency, matched_delay):
    T = 1.0 / fs
    zd = np.exp(zeros * T)
    zd[zeros == 0] = 1.0
    pd = np.exp(poles * T)
    pd[poles == 0] = 1.0
    n_inf = poles.size - zeros.size
    notes = []
    n_nyquist = n_inf - 1 if (matched_delay and n_inf > 0) else n_inf
    zd = np.concatenate([zd, -np.ones(n_nyquist)])
    if n_nyquist:
        notes.append(f"{n_nyquist} zero(s) at infinity mapped to z = -1")
    if matched_delay and n_inf > 0:
        notes.append("one zero at infinity kept at z = infinity (one sample of delay)")
    nyquist = fs / 2

    def ratio_at(f_hz: float) -> complex:
        analog = analog_frequency_response(zeros, poles, gain, np.array([f_hz]))[0]
        unit = _discrete_response(zd, pd, 1.0, np.array([np.exp(2j * np.pi * f_hz / fs)]))[0]
        return analog / unit

    def usable(f_hz: float) -> bool:
        analog = analog_frequency_response(zeros, poles, gain, np.array([f_hz]))[0]
        unit = _discrete_response(zd, pd, 1.0, np.array([np.exp(2j * np.pi * f_hz / fs)]))[0]
        return bool(np.isfinite(analog) and np.isfinite(unit) and abs(analog) > 0 and abs(unit) > 1e-300)

    if gain_frequency is not None:
        f_match = float(gain_frequency)
        if not (0 <= f_match <= nyquist):
            raise SpecificationError(
                f"gain_frequency {_format_hz(f_match)} Hz must lie in [0, {_format_hz(nyquist)}] Hz "
                f"(the Nyquist frequency of fs = {_format_hz(fs)} Hz)"
            )
        if not usable(f_match):
            raise SpecificationError(
                f"the response is zero or infinite at gain_frequency {_format_hz(f_match)} Hz; "
                "choose a frequency where it is finite and non-zero"
            )
        reason = "user-chosen frequency"
    else:
        has_origin = bool(np.any(zeros == 0) or np.any(poles == 0))
        peak_ref = _response_peak_frequency(zeros, poles, gain, fs)
        a_peak = abs(analog_frequency_response(zeros, poles, gain, np.array([peak_ref]))[0])
        a_nyq = abs(analog_frequency_response(zeros, poles, gain, np.array([nyquist]))[0])
        if not has_origin:
            f_match, reason = 0.0, "DC"
        elif n_nyquist == 0 and usable(nyquist) and a_nyq > 1e-3 * a_peak:
            f_match, reason = nyquist, "Nyquist frequency (z = -1)"
        else:
            f_match, reason = peak_ref, "peak of the analog response up to fs/4"
    ratio = ratio_at(f_match)
    if f_match == 0.0:
        k = float(ratio.real)  # both responses are real at DC
    elif f_match == nyquist and zeros.size == poles.size:
        # magnitude matched at Nyquist; sign of the high-frequency gain H(inf) = gain
        unit = _discrete_response(zd, pd, 1.0, np.array([-1.0 + 0j]))[0]
        k = float(math.copysign(abs(ratio), gain * unit.real))
    else:
        # magnitude matched there; the sign from where both responses are real
        sign = _low_frequency_sign(zeros, poles, gain, zd, pd)
        if sign is None:  # not a real-coefficient system: the sign closest in phase there
            sign = ratio.real if ratio.real != 0 else 1.0
            sign_note = "sign: the smaller phase error there (complex-coefficient system)"
        else:
            sign_note = "sign: the analog low-frequency asymptote c*s^m, real for a real system"
        k = float(math.copysign(abs(ratio), sign))
        notes.append(f"gain matched at {_format_hz(f_match)} Hz ({reason}); {sign_note}")
        return zd, pd, k, notes, f_match
    notes.append(f"gain matched at {_format_hz(f_match)} Hz ({reason})")
    return zd, pd, k, notes, f_match


def _is_real_system(roots: np.ndarray) -> bool:
    roots = np.asarray(roots, dtype=complex)
    if roots.size == 0:
        return True
    scale = max(1.0, float(np.max(np.abs(roots))))
    return bool(np.allclose(np.sort_complex(roots), np.sort_complex(roots.conj()),
                            rtol=1e-9, atol=1e-12 * scale))


def _low_frequency_sign(zeros, poles, gain, zd, pd) -> float | None:
    """Sign of the gain that makes the discrete response agree with the analog
    one as f -> 0, or None for a complex-coefficient system.

    Near s = 0 the analog response is ``c * s**m`` (``m`` = zeros minus poles at
    the origin) with ``c = gain * prod(-z) / prod(-p)`` over the other roots,
    real for a real system; the matched mapping ``z = exp(s T)`` turns
    ``s**m`` into ``((z - 1) / T)**m`` and the other factors into
    ``prod(1 - zd) / prod(1 - pd)``, also real.  Matching the sign there keeps
    the low-frequency phase right even when the magnitude is matched near a
    corner above Nyquist (the old rule -- the sign closest in phase at the
    matching frequency -- gave k < 0 and 180 deg of phase error at 1 Hz for the
    slip stage with op-amp poles at 2 kHz).
    """
    if not (_is_real_system(zeros) and _is_real_system(poles)):
        return None
    analog = complex(gain)
    for root in zeros[zeros != 0]:
        analog *= -root
    for root in poles[poles != 0]:
        analog /= -root
    discrete = 1.0 + 0j
    for root in zd[zd != 1.0]:
        discrete *= 1.0 - root
    for root in pd[pd != 1.0]:
        discrete /= 1.0 - root
    product = analog.real * discrete.real
    if not math.isfinite(product) or product == 0.0:
        return None
    return 1.0 if product > 0 else -1.0


def _response_peak_frequency(zeros, poles, gain, fs) -> float:
    """Frequency of the largest analog |H| on a log grid up to fs/4.

    Above fs/4 the zeros mapped to z = -1 pull the discrete response down, and a
    gain matched there would inflate the response everywhere else.
    """
    nyquist = fs / 2
    grid = np.geomspace(nyquist * 1e-5, nyquist * 0.5, 2000)
    mag = np.abs(analog_frequency_response(zeros, poles, gain, grid))
    mag[~np.isfinite(mag)] = 0.0
    return float(grid[int(np.argmax(mag))])


def _via_state_space(zeros, poles, gain, fs, method, discontinuity_correction):
    from scipy.signal import cont2discrete

    if zeros.size > poles.size:
        raise SpecificationError(
            f"improper analog system ({zeros.size} zeros, {poles.size} poles): "
            f"no {method} equivalent"
        )
    T = 1.0 / fs
    notes: list[str] = []
    pd = np.exp(poles * T)
    pd[poles == 0] = 1.0
    m = int(np.sum(zeros == 0))
    # ZOH: H(z) = (z-1)/z Z{H(s)/s}; FOH: H(z) = (z-1)^2/(T z) Z{H(s)/s^2}.  When H has
    # c = 1 (ZOH) or c = 2 (FOH) zeros at s = 0, G(s) = H(s)/s^c is strictly proper and
    # H(z) = (z-1)^c / T^(c-1) * Cg (zI - e^(Ag T))^-1 Bg exactly: the factor (z - 1)^c is
    # kept exact instead of being recovered as an ill-conditioned cluster of roots.
    c = {"zoh": 1 if m >= 1 else 0, "foh": 2 if m >= 2 else 0}.get(method, 0)
    if c:
        keep = np.ones(zeros.size, bool)
        keep[np.flatnonzero(zeros == 0)[:c]] = False
        Ag, Bg, Cg, _ = _state_space_from_zpk(zeros[keep], poles, gain)
        _, Phi, _ = _delta_form(Ag, T)
        zd, k, more = _zpk_from_discrete_ss(
            Phi, Bg / T, Cg, np.zeros((1, 1)), pd, T, poles_s=poles, n_at_one=c,
            prefix_scale=T ** (1 - c),
        )
        return zd, pd, k, notes + more
    A, B, C, D = _state_space_from_zpk(zeros, poles, gain)
    Ad, Phi, Gamma = _delta_form(A, T)
    if method == "zoh":
        Bd, Cd, Dd = Gamma @ B, C, D
    elif method == "foh":
        _, Bd, Cd, Dd, _ = cont2discrete((A, B, C, D), T, method="foh")
    else:  # impulse
        Bd = Ad @ B * T
        Cd = C
        jump = C @ B * T
        if discontinuity_correction:
            jump = jump / 2
            notes.append("h[0] = T h(0+)/2 (mid-point correction at the t = 0 jump)")
        Dd = jump + D
        if abs(D[0, 0]) > 0:
            notes.append("proper system: direct term D added to h[0] (Dirac area)")
    snap = 1 if (method == "foh" and m == 1) else 0
    zd, k, more = _zpk_from_discrete_ss(Phi, Bd / T, Cd, Dd, pd, T, poles_s=poles, snap_one=snap)
    return zd, pd, k, notes + more


#: A root whose effect on the band's magnitude response stays below this (dB) is
#: not a reason to warn, however close to or above Nyquist it is.
BAND_EFFECT_THRESHOLD_DB = 0.01


def _band_effect_db(root: complex, band: tuple[float, float]) -> float:
    """Largest |dB| by which the factor of one root (unity at DC) shapes the band."""
    f = np.geomspace(max(band[0], 1e-12), max(band[1], band[0], 1e-12), 200)
    s_ = 2j * np.pi * f
    factor = np.abs((s_ - root) / (-root))
    return float(np.max(np.abs(20.0 * np.log10(factor))))


def _faithfulness_warnings(
    filt: DiscreteFilter, band: tuple[float, float] | None = None, *, stacklevel: int = 3
) -> list[str]:
    """Warn about corners too close to Nyquist; return info notes (roots ignored).

    With a ``band``, a root above ``fs/4`` whose own factor changes the
    magnitude response over the band by less than
    :data:`BAND_EFFECT_THRESHOLD_DB` (e.g. an op-amp's closed-loop pole in the
    MHz range under a 1 Hz - 10 kHz band) is not a reason to warn: it is named
    in an info note instead.
    """
    fs = filt.fs
    nyquist = fs / 2
    roots = [r for r in np.concatenate([filt.analog_poles, filt.analog_zeros]) if abs(r) > 0]
    by_corner: dict[float, list[complex]] = {}
    for r in roots:
        by_corner.setdefault(round(float(abs(r)) / (2 * np.pi), 6), []).append(complex(r))
    infos: list[str] = []
    for fc in sorted(by_corner, reverse=True):
        if fc <= fs / 4:
            continue
        if band is not None:
            effect = sum(_band_effect_db(r, band) for r in by_corner[fc])
            if effect < BAND_EFFECT_THRESHOLD_DB:
                infos.append(
                    f"corner {_format_hz(fc)} Hz ignored for the faithfulness warnings: it changes "
                    f"the response over the band {_format_hz(band[0])}-{_format_hz(band[1])} Hz "
                    f"by only {effect:.2g} dB (< {BAND_EFFECT_THRESHOLD_DB:g} dB)"
                )
                continue
        if fc >= nyquist:
            warn_numerical(
                f"corner {_format_hz(fc)} Hz is above the Nyquist frequency {_format_hz(nyquist)} Hz "
                f"of fs = {_format_hz(fs)} Hz: no faithful discrete equivalent; simulate at a higher "
                f"rate (because a discrete-time response only exists below fs/2, the {filt.method} "
                "equivalent cannot follow the analog one around that corner)",
                stacklevel=stacklevel,
            )
        else:
            analog = filt.analog_response([fc])[0]
            discrete = filt.frequency_response([fc])[0]
            ratio = discrete / analog
            warn_numerical(
                f"corner {_format_hz(fc)} Hz is above fs/4 = {_format_hz(fs / 4)} Hz "
                f"(fs = {_format_hz(fs)} Hz): the {filt.method} equivalent is off by "
                f"{20 * np.log10(abs(ratio)):+.2f} dB and {np.degrees(np.angle(ratio)):+.1f} deg at "
                "that corner because frequency warping and aliasing grow above fs/4; "
                "use a higher sampling rate (or pre-warp at the frequency that matters)",
                stacklevel=stacklevel,
            )
    return infos


def discretize(
    zeros: ArrayLike,
    poles: ArrayLike,
    gain: float,
    fs: float,
    *,
    method: Method,
    prewarp: float | None = None,
    gain_frequency: float | None = None,
    matched_delay: bool | None = None,
    discontinuity_correction: bool | None = None,
    check: bool = True,
    band: tuple[float, float] | None = None,
) -> DiscreteFilter:
    """Discrete-time equivalent of an analog ZPK.

    Parameters
    ----------
    zeros, poles
        Analog roots in rad/s (s-domain), real or in conjugate pairs.  Zeros at
        infinity are implied by ``len(poles) > len(zeros)``.  Roots whose
        magnitude is below 1e-9 of the largest root are taken to be at
        ``s = 0`` exactly; pole-zero pairs at ``s = 0`` are cancelled (other
        near-cancellations are kept as given).
    gain
        Real gain of ``H(s) = gain * prod(s - zeros) / prod(s - poles)``.
    fs
        Sampling rate in Hz.
    method
        ``"tustin"``, ``"zoh"``, ``"foh"``, ``"matched"`` or ``"impulse"`` (see
        the module documentation for each convention).
    prewarp
        Tustin only: frequency in Hz, ``0 < prewarp < fs/2``, where the discrete
        response equals the analog one exactly.
    gain_frequency
        Matched only: frequency in Hz (``0`` = DC, ``fs/2`` = Nyquist) where the
        gain is matched.  Default: chosen automatically (DC, else Nyquist, else
        the analog response peak up to fs/4).
    matched_delay
        Matched only: leave one zero at infinity at ``z = inf`` (one sample of
        delay) instead of mapping it to ``z = -1``.  Default ``False``.
    discontinuity_correction
        Impulse only: use ``h[0] = T h(0+)/2`` at the t = 0 jump.  Default
        ``True``.
    check
        Emit :func:`~circuitlab.errors.warn_numerical` warnings for corners above
        ``fs/4`` or at/above Nyquist (see the faithfulness rule).
    band
        ``(f_lo, f_hi)`` in Hz of interest, if known: a corner above ``fs/4``
        whose own pole or zero changes the magnitude response over the band
        by less than :data:`BAND_EFFECT_THRESHOLD_DB` (0.01 dB) does not warn
        and is named in :attr:`DiscreteFilter.notes` instead (an op-amp's
        3 MHz closed-loop pole under a 1 Hz - 10 kHz band at 100 kHz).

    Returns
    -------
    DiscreteFilter
        ZPK (and SOS) with ``fs`` and the analog ZPK attached.

    Raises
    ------
    circuitlab.errors.SpecificationError
        For an unknown method, an option given with a method that does not use
        it (e.g. ``prewarp`` with ``"zoh"``), a pre-warp frequency outside
        ``(0, fs/2)``, a non-real system, or an improper system.
    """
    if method not in METHODS:
        raise SpecificationError(f"unknown method {method!r}: choose one of {', '.join(METHODS)}")
    try:
        fs = float(fs)
        gain = float(np.real_if_close(gain))
    except (TypeError, ValueError):
        raise SpecificationError("fs and gain must be real numbers") from None
    if not (math.isfinite(fs) and fs > 0):
        raise SpecificationError(f"fs must be a positive number of Hz, got {fs}")
    if not math.isfinite(gain):
        raise SpecificationError("gain must be finite")
    method_options = {
        "prewarp": (prewarp, "tustin"),
        "gain_frequency": (gain_frequency, "matched"),
        "matched_delay": (matched_delay, "matched"),
        "discontinuity_correction": (discontinuity_correction, "impulse"),
    }
    for option, (value, owner) in method_options.items():
        if value is not None and method != owner:
            raise SpecificationError(
                f"{option} applies only to method '{owner}', not '{method}' "
                "(it would be silently ignored)"
            )
    if prewarp is not None:
        prewarp = float(prewarp)
        if not (0 < prewarp < fs / 2):
            raise SpecificationError(
                f"prewarp {_format_hz(prewarp)} Hz must lie strictly between 0 and the Nyquist "
                f"frequency {_format_hz(fs / 2)} Hz of fs = {_format_hz(fs)} Hz"
            )
    z = _as_roots(zeros, "zeros")
    p = _as_roots(poles, "poles")
    scale = float(np.max(np.abs(np.concatenate([z, p])), initial=0.0))
    z = _snap_origin(_check_conjugate(z, "zeros", scale), scale)
    p = _snap_origin(_check_conjugate(p, "poles", scale), scale)
    cancelled = min(int(np.sum(z == 0)), int(np.sum(p == 0)))
    if cancelled:
        z = np.delete(z, np.flatnonzero(z == 0)[:cancelled])
        p = np.delete(p, np.flatnonzero(p == 0)[:cancelled])
    if z.size > p.size:
        raise SpecificationError(
            f"improper analog system ({z.size} zeros, {p.size} poles): it has no causal "
            "discrete equivalent"
        )

    gain_frequency_used = None
    if method == "tustin":
        zd, pd, k, notes = _tustin(z, p, gain, fs, prewarp)
    elif method == "matched":
        zd, pd, k, notes, gain_frequency_used = _matched(
            z, p, gain, fs, gain_frequency, bool(matched_delay)
        )
    else:
        zd, pd, k, notes = _via_state_space(
            z, p, gain, fs, method,
            True if discontinuity_correction is None else bool(discontinuity_correction),
        )
    if cancelled:
        notes.insert(0, f"{cancelled} pole-zero pair(s) at s = 0 cancelled")
    filt = DiscreteFilter(
        z=_readonly(zd), p=_readonly(pd), k=float(k), fs=fs, method=method, prewarp=prewarp,
        analog_zeros=_readonly(z), analog_poles=_readonly(p), analog_gain=gain,
        gain_frequency=gain_frequency_used, notes=tuple(notes),
    )
    if check:
        infos = _faithfulness_warnings(
            filt, None if band is None else (float(band[0]), float(band[1])),
        )
        if infos:
            filt = replace(filt, notes=filt.notes + tuple(infos))
    return filt
