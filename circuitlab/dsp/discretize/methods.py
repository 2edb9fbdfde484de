"""Discrete-time equivalents of analog transfer functions (c2d).

An analog block is given in ZPK form — ``zeros`` and ``poles`` in rad/s
(s-domain) and a real ``gain`` — so that ``H(s) = gain * prod(s - zeros) /
prod(s - poles)``.  :func:`discretize` turns it into a :class:`DiscreteFilter`
(z-domain ZPK with the sampling rate attached, SOS on request) with one of the
methods users expect:

``"tustin"``
    Bilinear transform ``s = K (z - 1) / (z + 1)`` with ``K = 2 fs``, or, with
    ``prewarp=f0``, ``K = omega0 / tan(omega0 / (2 fs))`` so that the discrete
    response equals the analog one *exactly* at ``f0``.  Computed root by root
    in ZPK form (``z = (K + s) / (K - s)``); zeros at infinity map to
    ``z = -1``.  (``scipy.signal.bilinear`` does no pre-warping.)
``"zoh"``
    Zero-order hold (step invariance): the discrete step response equals the
    sampled analog step response.
``"foh"``
    First-order (triangle) hold: the discrete response to a piecewise-linear
    input equals the sampled analog response (``scipy.signal.cont2discrete``
    ``method="foh"``).
``"matched"``
    Matched pole-zero: every finite pole and zero maps to ``z = exp(s / fs)``;
    zeros *at* ``s = 0`` map to ``z = 1`` exactly; each zero at infinity maps to
    ``z = -1`` (the Nyquist frequency, where an analog response that falls off
    to infinity is "as far as it gets" in discrete time).  With
    ``matched_delay=True`` one of the zeros at infinity is left at ``z = inf``
    instead (one sample of delay, the "modified matched" variant, used when the
    output of a sample must not depend on the same sample's input).  The gain is
    matched at one frequency where the response is non-zero: DC when the
    analog system has neither poles nor zeros at ``s = 0`` (low-pass); else the
    Nyquist frequency (``z = -1`` against the analog response at
    ``omega = pi fs``) when it is non-zero there (high-pass); else the peak of
    the analog response up to ``fs / 4`` (band-pass; higher up the zeros at
    ``z = -1`` dominate the discrete response); or a frequency chosen with
    ``gain_frequency``.
``"impulse"``
    Impulse invariance with the usual ``T = 1 / fs`` scaling:
    ``h[n] = T h(n T)`` for ``n >= 1``.  At ``n = 0`` the analog impulse
    response of a system with relative degree one jumps from 0 to ``h(0+)``;
    with ``discontinuity_correction=True`` (default) ``h[0] = T h(0+) / 2`` (the
    mid-point value, Jackson 2000, which removes the O(T) DC-gain error);
    ``False`` gives ``h[0] = T h(0+)`` (``scipy.signal.cont2discrete``
    ``method="impulse"``).  A *proper* (not strictly proper) system
    ``H(s) = D + H_sp(s)`` has a Dirac ``D delta(t)`` in its impulse response,
    which cannot be sampled: it is mapped to its area, i.e. ``D`` is added to
    ``h[0]`` (so a constant pass-through stays a pass-through).  Impulse
    invariance aliases: a high-pass does not keep an exact zero at DC.

ZOH, FOH and impulse invariance go through a balanced real state-space
realization built section by section from the roots (first- and second-order
sections only, never an ``(b, a)`` polynomial of the whole filter); their
discrete poles are ``exp(p / fs)`` exactly, their zeros are the transmission
zeros of the discrete state-space model (generalized eigenvalues of the
Rosenbrock pencil).  Results are kept as ZPK and exported as SOS.

Faithfulness rule
-----------------
Each analog pole or zero with a corner frequency ``f_c = |s| / (2 pi)`` is
checked against the sampling rate, and :func:`circuitlab.errors.warn_numerical`
explains any problem:

* ``f_c >= fs / 2``: the corner is at or above the Nyquist frequency and the
  discrete response cannot follow the analog one there — no method gives a
  faithful equivalent; simulate at a higher rate.
* ``fs / 4 < f_c < fs / 2``: the equivalent is distorted near the corner.  For
  scale: a first-order section with ``f_c = fs / 4`` is already 0.9 dB off at
  its corner with Tustin without pre-warping (frequency warping compresses
  ``fs / 4`` to ``0.21 fs``), and ZOH, matched and impulse invariance are worse
  (they alias).  The warning quotes the actual magnitude and phase error of the
  chosen method at that corner.

Examples
--------
>>> import numpy as np
>>> wc = 2 * np.pi * 10.0
>>> filt = discretize([0.0], [-wc], 1.0, 1000.0, method="matched")
>>> bool(filt.z[0] == 1.0)
True
>>> bool(np.isclose(abs(filt.frequency_response([500.0])[0]), 500 / np.hypot(500, 10)))
True
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from circuitlab.errors import SpecificationError, warn_numerical

__all__ = [
    "METHODS",
    "DiscreteFilter",
    "DiscretizationErrorReport",
    "MethodComparison",
    "analog_frequency_response",
    "analog_group_delay",
    "discretize",
    "compare_methods",
]

METHODS: tuple[str, ...] = ("tustin", "zoh", "foh", "matched", "impulse")

Method = Literal["tustin", "zoh", "foh", "matched", "impulse"]

#: Relative tolerance under which a root is taken to be at ``s = 0``.
_ORIGIN_TOLERANCE = 1e-9


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------


def _format_hz(value: float) -> str:
    """Format a frequency in Hz compactly: 1061, 670.2, 2000, 50000."""
    text = f"{value:.1f}".rstrip("0").rstrip(".")
    return text if text not in ("", "-0") else "0"


def _readonly(array: ArrayLike, dtype: Any = complex) -> NDArray[Any]:
    result = np.array(array, dtype=dtype).reshape(-1)
    result.setflags(write=False)
    return result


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


def analog_frequency_response(
    zeros: ArrayLike, poles: ArrayLike, gain: float, freqs: ArrayLike
) -> NDArray[np.complex128]:
    """Complex response ``H(j 2 pi f)`` of an analog ZPK.

    Parameters
    ----------
    zeros, poles
        Roots in rad/s.
    gain
        Real gain of ``H(s) = gain * prod(s - zeros) / prod(s - poles)``.
    freqs
        Frequencies in Hz (any shape).

    Returns
    -------
    numpy.ndarray
        Complex response, same shape as ``freqs``.
    """
    z = np.asarray(zeros, dtype=complex).reshape(-1)
    p = np.asarray(poles, dtype=complex).reshape(-1)
    f = np.asarray(freqs, dtype=float)
    s = 2j * np.pi * f[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        num = np.prod(s - z, axis=-1) if z.size else np.ones(f.shape, complex)
        den = np.prod(s - p, axis=-1) if p.size else np.ones(f.shape, complex)
        return gain * num / den


def analog_group_delay(zeros: ArrayLike, poles: ArrayLike, freqs: ArrayLike) -> NDArray[np.float64]:
    """Group delay ``-d(phase)/d(omega)`` in seconds of an analog ZPK.

    Uses ``tau = sum_p Re(1/(j w - p)) - sum_z Re(1/(j w - z))`` (exact).

    Parameters
    ----------
    zeros, poles
        Roots in rad/s.
    freqs
        Frequencies in Hz (any shape, non-zero where a root is at ``s = 0``).

    Returns
    -------
    numpy.ndarray
        Group delay in seconds, same shape as ``freqs``.
    """
    z = np.asarray(zeros, dtype=complex).reshape(-1)
    p = np.asarray(poles, dtype=complex).reshape(-1)
    s = 2j * np.pi * np.asarray(freqs, dtype=float)[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = np.sum((1.0 / (s - p)).real, axis=-1) - np.sum((1.0 / (s - z)).real, axis=-1)
    return tau


def _discrete_response(
    z: NDArray[np.complex128], p: NDArray[np.complex128], k: float, points: NDArray[np.complex128]
) -> NDArray[np.complex128]:
    points = np.asarray(points, dtype=complex)
    with np.errstate(divide="ignore", invalid="ignore"):
        num = np.prod(points[..., None] - z, axis=-1) if z.size else np.ones(points.shape, complex)
        den = np.prod(points[..., None] - p, axis=-1) if p.size else np.ones(points.shape, complex)
        return k * num / den


def _discrete_group_delay_samples(
    z: NDArray[np.complex128], p: NDArray[np.complex128], theta: NDArray[np.float64]
) -> NDArray[np.float64]:
    e = np.exp(1j * np.asarray(theta, dtype=float))[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = np.sum((e / (e - p)).real, axis=-1) - np.sum((e / (e - z)).real, axis=-1)
    return tau


# ---------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class DiscretizationErrorReport:
    """Discrete versus analog response over a band.

    Attributes
    ----------
    freqs
        Frequencies in Hz, shape ``(n,)``.
    analog, discrete
        Complex responses, shape ``(n,)``.
    magnitude_error_db
        ``20 log10 |H_d / H_a|`` per frequency.
    phase_error_deg
        ``angle(H_d / H_a)`` in degrees, wrapped to (-180, 180].
    group_delay_analog, group_delay_discrete
        Group delays in seconds.
    method, fs, band
        What was compared.
    """

    freqs: NDArray[np.float64]
    analog: NDArray[np.complex128]
    discrete: NDArray[np.complex128]
    magnitude_error_db: NDArray[np.float64]
    phase_error_deg: NDArray[np.float64]
    group_delay_analog: NDArray[np.float64]
    group_delay_discrete: NDArray[np.float64]
    method: str
    fs: float
    band: tuple[float, float]

    @property
    def max_magnitude_error_db(self) -> float:
        """Largest absolute magnitude error over the band, in dB."""
        return float(np.max(np.abs(self.magnitude_error_db)))

    @property
    def max_phase_error_deg(self) -> float:
        """Largest absolute phase error over the band, in degrees."""
        return float(np.max(np.abs(self.phase_error_deg)))

    @property
    def max_group_delay_error_s(self) -> float:
        """Largest absolute group-delay difference over the band, in seconds."""
        return float(np.max(np.abs(self.group_delay_discrete - self.group_delay_analog)))

    def summary(self) -> str:
        """One line: method, fs, band and the three maxima."""
        return (
            f"{self.method} at fs = {_format_hz(self.fs)} Hz over "
            f"{_format_hz(self.band[0])}-{_format_hz(self.band[1])} Hz: "
            f"max |magnitude error| {self.max_magnitude_error_db:.3g} dB, "
            f"max |phase error| {self.max_phase_error_deg:.3g} deg, "
            f"max |group delay error| {self.max_group_delay_error_s * 1e6:.3g} us"
        )

    def to_csv(self, path: str | Path) -> Path:
        """Write the per-frequency comparison to ``path`` (atomically).

        Columns: ``frequency_hz, analog_db, discrete_db, magnitude_error_db,
        analog_phase_deg, discrete_phase_deg, phase_error_deg,
        group_delay_analog_s, group_delay_discrete_s``.
        """
        from circuitlab.io.files import atomic_write_text

        rows = ["frequency_hz,analog_db,discrete_db,magnitude_error_db,analog_phase_deg,"
                "discrete_phase_deg,phase_error_deg,group_delay_analog_s,group_delay_discrete_s"]
        with np.errstate(divide="ignore"):
            adb = 20 * np.log10(np.abs(self.analog))
            ddb = 20 * np.log10(np.abs(self.discrete))
        for i, f in enumerate(self.freqs):
            rows.append(
                ",".join(
                    repr(float(v))
                    for v in (
                        f, adb[i], ddb[i], self.magnitude_error_db[i],
                        np.degrees(np.angle(self.analog[i])), np.degrees(np.angle(self.discrete[i])),
                        self.phase_error_deg[i], self.group_delay_analog[i],
                        self.group_delay_discrete[i],
                    )
                )
            )
        return atomic_write_text(path, "\n".join(rows) + "\n")

    def plot(self, ax: Any = None) -> Any:
        """Plot magnitude of both responses (and the error) on ``ax``; return the axes."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        with np.errstate(divide="ignore"):
            ax.semilogx(self.freqs, 20 * np.log10(np.abs(self.analog)), label="analog")
            ax.semilogx(self.freqs, 20 * np.log10(np.abs(self.discrete)), "--",
                        label=f"{self.method} (fs = {_format_hz(self.fs)} Hz)")
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("magnitude (dB)")
        ax.set_title(f"max error {self.max_magnitude_error_db:.2g} dB, "
                     f"{self.max_phase_error_deg:.2g} deg")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        return ax


@dataclass(frozen=True, eq=False)
class DiscreteFilter:
    """A discrete-time filter in ZPK form with its sampling rate and provenance.

    ``H(z) = k * prod(z - z_i) / prod(z - p_i)``; a pole or zero count
    difference is a delay (more poles than zeros) as written.

    Attributes
    ----------
    z, p
        Discrete zeros and poles (read-only complex arrays).
    k
        Real gain.
    fs
        Sampling rate in Hz.
    method
        Discretization method (one of :data:`METHODS`).
    prewarp
        Pre-warp frequency in Hz (Tustin only) or ``None``.
    analog_zeros, analog_poles, analog_gain
        The analog ZPK (rad/s) it was made from, for error reports.
    gain_frequency
        Frequency (Hz) where the gain was matched (``"matched"``), else ``None``.
    notes
        Conventions applied (e.g. how many zeros at infinity went to ``z = -1``).
    """

    z: NDArray[np.complex128]
    p: NDArray[np.complex128]
    k: float
    fs: float
    method: str
    prewarp: float | None = None
    analog_zeros: NDArray[np.complex128] = field(default_factory=lambda: _readonly([]))
    analog_poles: NDArray[np.complex128] = field(default_factory=lambda: _readonly([]))
    analog_gain: float = 1.0
    gain_frequency: float | None = None
    notes: tuple[str, ...] = ()

    @property
    def sos(self) -> NDArray[np.float64]:
        """Second-order sections (``scipy.signal.zpk2sos``), shape ``(n_sections, 6)``."""
        from scipy.signal import zpk2sos

        z, p = self.z, self.p
        if z.size > p.size:
            raise SpecificationError(
                f"{self.method} result has more zeros than poles (non-causal); no SOS form"
            )
        delay = p.size - z.size
        # zpk2sos pads missing zeros at z = 0 (dropping the delay that the literal
        # ZPK has); put the delay back by removing those zeros at the origin, i.e.
        # shifting the numerator of sections with b2 = 0 by one sample.
        sos = zpk2sos(np.concatenate([z, np.zeros(delay)]), p, self.k)
        for row in sos[::-1]:
            while delay and row[2] == 0.0 and (row[0] != 0.0 or row[1] != 0.0):
                row[1:3] = row[0:2].copy()
                row[0] = 0.0
                delay -= 1
            if not delay:
                break
        if delay:  # pragma: no cover - zpk2sos always keeps the padded origin zeros
            raise SpecificationError("could not express the delay of the filter in SOS form")
        return sos

    @property
    def order(self) -> int:
        """Number of poles."""
        return int(self.p.size)

    def frequency_response(self, freqs: ArrayLike) -> NDArray[np.complex128]:
        """Complex response ``H(exp(j 2 pi f / fs))`` at ``freqs`` (Hz, any shape)."""
        f = np.asarray(freqs, dtype=float)
        return _discrete_response(self.z, self.p, self.k, np.exp(2j * np.pi * f / self.fs))

    def analog_response(self, freqs: ArrayLike) -> NDArray[np.complex128]:
        """Complex response of the analog system it was made from at ``freqs`` (Hz)."""
        return analog_frequency_response(self.analog_zeros, self.analog_poles, self.analog_gain, freqs)

    def group_delay(self, freqs: ArrayLike) -> NDArray[np.float64]:
        """Group delay in seconds at ``freqs`` (Hz), exact from the roots."""
        theta = 2 * np.pi * np.asarray(freqs, dtype=float) / self.fs
        return _discrete_group_delay_samples(self.z, self.p, theta) / self.fs

    def filter(self, x: ArrayLike, *, axis: int = -1) -> NDArray[np.float64]:
        """Filter ``x`` along ``axis`` (zero initial state) with the SOS form."""
        from scipy.signal import sosfilt

        return sosfilt(self.sos, np.asarray(x, dtype=float), axis=axis)

    def impulse_response(self, n_samples: int) -> NDArray[np.float64]:
        """First ``n_samples`` samples of the response to a unit sample at n = 0."""
        x = np.zeros(int(n_samples))
        x[0] = 1.0
        return self.filter(x)

    def step_response(self, n_samples: int) -> NDArray[np.float64]:
        """First ``n_samples`` samples of the response to a unit step."""
        return self.filter(np.ones(int(n_samples)))

    def error_report(
        self,
        *,
        band: tuple[float, float],
        n: int = 400,
        spacing: Literal["log", "linear"] = "log",
    ) -> DiscretizationErrorReport:
        """Compare the discrete response with the analog one over ``band``.

        Parameters
        ----------
        band
            ``(f_lo, f_hi)`` in Hz with ``0 < f_lo < f_hi < fs / 2``
            (``f_lo = 0`` is allowed with linear spacing).
        n
            Number of frequencies.
        spacing
            ``"log"`` (default) or ``"linear"`` spacing of the frequencies.

        Returns
        -------
        DiscretizationErrorReport
            Per-frequency errors; maxima as properties.

        Raises
        ------
        circuitlab.errors.SpecificationError
            If the band is empty, not positive for log spacing, or reaches
            the Nyquist frequency.
        """
        f_lo, f_hi = (float(v) for v in band)
        nyquist = self.fs / 2
        if not (0 <= f_lo < f_hi):
            raise SpecificationError(f"band must satisfy 0 <= f_lo < f_hi, got ({f_lo}, {f_hi})")
        if f_hi >= nyquist:
            raise SpecificationError(
                f"band upper edge {_format_hz(f_hi)} Hz is not below the Nyquist frequency "
                f"{_format_hz(nyquist)} Hz of fs = {_format_hz(self.fs)} Hz; use e.g. "
                f"{_format_hz(0.98 * nyquist)} Hz"
            )
        if spacing == "log":
            if f_lo <= 0:
                raise SpecificationError("log spacing needs f_lo > 0")
            freqs = np.geomspace(f_lo, f_hi, int(n))
        elif spacing == "linear":
            freqs = np.linspace(f_lo, f_hi, int(n))
        else:
            raise SpecificationError(f"unknown spacing {spacing!r}: use 'log' or 'linear'")
        analog = self.analog_response(freqs)
        discrete = self.frequency_response(freqs)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = discrete / analog
            mag = 20 * np.log10(np.abs(ratio))
        phase = np.degrees(np.angle(ratio))
        gd_a = analog_group_delay(self.analog_zeros, self.analog_poles, freqs)
        gd_d = self.group_delay(freqs)
        return DiscretizationErrorReport(
            freqs=_readonly(freqs, float), analog=_readonly(analog), discrete=_readonly(discrete),
            magnitude_error_db=_readonly(mag, float), phase_error_deg=_readonly(phase, float),
            group_delay_analog=_readonly(gd_a, float), group_delay_discrete=_readonly(gd_d, float),
            method=self.method, fs=self.fs, band=(f_lo, f_hi),
        )

    def to_json_dict(self) -> dict[str, Any]:
        """Plain-JSON form: ``z`` and ``p`` as lists of ``[re, im]``, ``k``, ``fs``, ``method``, ``prewarp``."""
        return {
            "z": [[float(r.real), float(r.imag)] for r in self.z],
            "p": [[float(r.real), float(r.imag)] for r in self.p],
            "k": float(self.k),
            "fs": float(self.fs),
            "method": self.method,
            "prewarp": None if self.prewarp is None else float(self.prewarp),
        }

    def summary(self) -> str:
        """Multi-line human-readable description."""
        lines = [f"discrete equivalent ({self.method}"
                 + (f", prewarp {_format_hz(self.prewarp)} Hz" if self.prewarp else "")
                 + f") at fs = {_format_hz(self.fs)} Hz, order {self.order}"]
        lines.append("  zeros: " + ", ".join(f"{r:.6g}" for r in self.z))
        lines.append("  poles: " + ", ".join(f"{r:.6g}" for r in self.p))
        lines.append(f"  gain:  {self.k:.9g}")
        lines.extend(f"  note:  {note}" for note in self.notes)
        return "\n".join(lines)


# ---------------------------------------------------------------------------
# state-space route (ZOH, FOH, impulse)
# ---------------------------------------------------------------------------


def _section_state_space(b: NDArray[np.float64], a: NDArray[np.float64]) -> tuple[NDArray, ...]:
    """Controllable canonical form of one analog SOS row (order <= 2)."""
    if abs(a[0]) > 0:  # second order
        b = b / a[0]
        a = a / a[0]
        A = np.array([[-a[1], -a[2]], [1.0, 0.0]])
        B = np.array([[1.0], [0.0]])
        C = np.array([[b[1] - b[0] * a[1], b[2] - b[0] * a[2]]])
        D = np.array([[b[0]]])
    elif abs(a[1]) > 0:  # first order: (b1 s + b2) / (a1 s + a2)
        if abs(b[0]) > 0:
            raise SpecificationError("improper analog section (more zeros than poles)")
        b1, b2 = b[1] / a[1], b[2] / a[1]
        a2 = a[2] / a[1]
        A = np.array([[-a2]])
        B = np.array([[1.0]])
        C = np.array([[b2 - b1 * a2]])
        D = np.array([[b1]])
    else:  # constant
        A = np.zeros((0, 0))
        B = np.zeros((0, 1))
        C = np.zeros((1, 0))
        D = np.array([[b[2] / a[2]]])
    return A, B, C, D


def _state_space_from_zpk(
    zeros: NDArray[np.complex128], poles: NDArray[np.complex128], gain: float
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Balanced real state-space realization, cascaded from second-order sections."""
    from scipy.linalg import matrix_balance
    from scipy.signal import zpk2sos

    sos = zpk2sos(zeros, poles, gain, analog=True)
    A = np.zeros((0, 0))
    B = np.zeros((0, 1))
    C = np.zeros((1, 0))
    D = np.array([[1.0]])
    for row in sos:
        A2, B2, C2, D2 = _section_state_space(np.asarray(row[:3], float), np.asarray(row[3:], float))
        n1, n2 = A.shape[0], A2.shape[0]
        A = np.block([[A, np.zeros((n1, n2))], [B2 @ C, A2]])
        B = np.vstack([B, B2 @ D])
        C = np.hstack([D2 @ C, C2])
        D = D2 @ D
    n = A.shape[0]
    if n:
        # balance the whole system matrix [[A, B], [C, D]]: a diagonal state
        # similarity plus input scaling t and output scaling 1/t (H unchanged)
        _, scaling = matrix_balance(np.block([[A, B], [C, D]]), permute=False, separate=True)
        t = np.asarray(scaling[0], dtype=float)
        A = A * t[None, :n] / t[:n, None]
        B = B * t[n] / t[:n, None]
        C = C * t[None, :n] / t[n]
    return A, B, C, D


def _transmission_zeros(A: NDArray, B: NDArray, C: NDArray, D: NDArray) -> NDArray[np.complex128]:
    """Finite zeros of a SISO state-space model from the Rosenbrock pencil."""
    from scipy.linalg import eig

    n = A.shape[0]
    if n == 0:
        return np.zeros(0, complex)
    M = np.block([[A, B], [C, D]])
    N = np.zeros((n + 1, n + 1))
    N[:n, :n] = np.eye(n)
    alpha, beta = eig(M, N, right=False, homogeneous_eigvals=True)
    scale = max(np.linalg.norm(M, 1), 1.0)
    finite = np.abs(beta) > 1e-9 * np.abs(alpha) / scale + 1e-300
    finite &= np.abs(alpha) < 1e8 * scale * np.abs(beta)
    return alpha[finite] / beta[finite]


def _delta_form(A: NDArray, T: float) -> tuple[NDArray, NDArray, NDArray]:
    """``e^(A T)``, ``Phi = (e^(A T) - I) / T`` and ``Gamma = int_0^T e^(A tau) dtau``.

    ``Phi = A Gamma / T`` has no cancellation, so the discrete model stays well
    conditioned however fast the sampling (the delta operator, w = (z - 1) / T).
    """
    from scipy.linalg import expm

    n = A.shape[0]
    block = np.zeros((2 * n, 2 * n))
    block[:n, :n] = A * T
    block[:n, n:] = np.eye(n) * T
    E = expm(block)
    Ad, Gamma = E[:n, :n], E[:n, n:]
    return Ad, A @ Gamma / T, Gamma


def _refine_zeros(
    A: NDArray,
    B: NDArray,
    C: NDArray,
    D: NDArray,
    zeros: NDArray[np.complex128],
    poles: NDArray[np.complex128],
    max_iterations: int = 100,
) -> NDArray[np.complex128]:
    """Polish the zeros of ``G(w) = C (wI - A)^-1 B + D`` (poles ``poles``) together.

    The pencil's eigenvalues can be much less accurate than the model itself for
    zeros far outside the spectrum of ``A`` (the sampling zeros of a fast-sampled
    hold equivalent).  The Ehrlich-Aberth iteration on the numerator
    ``N = G * prod(w - poles)`` (``N'/N = G'/G + sum 1/(w - pole)``), started
    from the pencil's zeros, brings all of them to the accuracy the model
    supports without two estimates collapsing onto one root.  If it breaks down
    the pencil's values are returned unchanged (the caller checks the result).
    """
    n = A.shape[0]
    m = zeros.size
    if n == 0 or m == 0:
        return zeros
    eye = np.eye(n)
    b = B[:, 0].astype(complex)
    c = C[0].astype(complex)
    d = complex(D[0, 0])

    def log_derivative(w: complex) -> complex:
        x = np.linalg.solve(w * eye - A, b)
        y = np.linalg.solve(w * eye - A, x)
        value = complex(c @ x + d)
        if value == 0:
            return complex("inf")
        return complex(-(c @ y)) / value + complex(np.sum(1.0 / (w - poles)))

    scale = max(float(np.max(np.abs(zeros))), float(np.max(np.abs(poles), initial=0.0)), 1.0)
    # start slightly off the real axis: real starting points of a real function
    # would stay real and could never reach a complex pair
    turn = np.exp(1j * (0.3 + 0.7 * np.arange(m) / max(m, 1)))
    w = np.array(zeros, dtype=complex) + 1e-4 * np.maximum(np.abs(zeros), 1e-6 * scale) * turn
    try:
        with np.errstate(all="ignore"):
            for _ in range(max_iterations):
                largest = 0.0
                for i in range(m):
                    ratio = log_derivative(w[i])
                    if not np.isfinite(ratio):
                        continue  # exactly on a root
                    others = np.delete(w, i)
                    correction = ratio - (np.sum(1.0 / (w[i] - others)) if others.size else 0.0)
                    step = 1.0 / correction
                    if not np.isfinite(step):
                        raise FloatingPointError
                    w[i] -= step
                    largest = max(largest, abs(step) / max(abs(w[i]), 1e-3 * scale))
                if largest < 1e-12:
                    break
    except (np.linalg.LinAlgError, FloatingPointError, ZeroDivisionError):
        return zeros
    return w if np.all(np.isfinite(w)) else zeros


def _ss_response(A, B, C, D, point: complex) -> complex:
    n = A.shape[0]
    if n == 0:
        return complex(D[0, 0])
    x = np.linalg.solve(point * np.eye(n) - A, B[:, 0].astype(complex))
    return complex(C[0] @ x + D[0, 0])


def _pair_conjugates(roots: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """Make numerically conjugate-symmetric roots exactly so (average the pairs)."""
    roots = np.array(roots, dtype=complex)
    roots[np.abs(roots) < 1e-13] = 0.0
    tol = 1e-7
    near_real = np.abs(roots.imag) <= tol * np.maximum(np.abs(roots), 1.0)
    out = list(roots[near_real].real + 0j)
    upper = list(roots[~near_real & (roots.imag > 0)])
    lower = list(roots[~near_real & (roots.imag < 0)])
    for root in upper:
        if lower:
            j = int(np.argmin([abs(root - np.conj(other)) for other in lower]))
            mate = lower.pop(j)
            mean = (root + np.conj(mate)) / 2
            out.extend([mean, np.conj(mean)])
        else:
            out.append(complex(root.real))
    out.extend(complex(r.real) for r in lower)
    return np.array(out, dtype=complex)


def _zpk_from_discrete_ss(
    Phi: NDArray,
    Bw: NDArray,
    C: NDArray,
    D: NDArray,
    poles: NDArray,
    T: float,
    *,
    poles_s: NDArray,
    n_at_one: int = 0,
    snap_one: int = 0,
    prefix_scale: float = 1.0,
) -> tuple[NDArray, float, list[str]]:
    """Zeros and gain of ``H(z) = prefix_scale (z - 1)**n_at_one G(z)``.

    ``G(z) = C (w I - Phi)^-1 Bw + D`` with ``w = (z - 1) / T`` (delta form of the
    discrete model ``(I + T Phi, T Bw, C, D)``); its zeros are found in ``w``
    and mapped to ``z = 1 + T w``.  ``snap_one`` zeros nearest to 1 (within
    1e-4) are set to exactly 1.
    """
    notes: list[str] = []
    delta_poles = np.expm1(poles_s * T) / T
    zeros = 1.0 + T * _refine_zeros(Phi, Bw, C, D, _transmission_zeros(Phi, Bw, C, D), delta_poles)
    if snap_one and zeros.size:
        order = [i for i in np.argsort(np.abs(zeros - 1.0))[:snap_one] if abs(zeros[i] - 1.0) < 1e-4]
        zeros = np.concatenate([np.ones(len(order), complex), _pair_conjugates(np.delete(zeros, order))])
        if order:
            notes.append(f"{len(order)} discrete zero(s) placed exactly at z = 1 (exact factor of the hold)")
    else:
        zeros = _pair_conjugates(zeros)
    if n_at_one:
        zeros = np.concatenate([np.ones(n_at_one, complex), zeros])
        notes.append(f"{n_at_one} discrete zero(s) exactly at z = 1 (exact factor of the hold)")

    def response(point: complex) -> complex:
        w = (point - 1.0) / T
        return prefix_scale * (point - 1.0) ** n_at_one * _ss_response(Phi, Bw, C, D, w)

    # gain from a point on the unit circle far from every root
    theta = np.linspace(0.05, 0.95, 37) * np.pi
    pts = np.exp(1j * theta)
    roots = np.concatenate([zeros, poles])
    dist = np.min(np.abs(pts[:, None] - roots[None, :]), axis=1) if roots.size else np.ones_like(theta)
    point = pts[int(np.argmax(dist))]
    unit = _discrete_response(zeros, poles, 1.0, np.array([point]))[0]
    ratio = response(point) / unit
    k = float(ratio.real)
    if abs(ratio.imag) > 1e-6 * abs(ratio):
        warn_numerical(
            f"discrete gain has a relative imaginary part {abs(ratio.imag) / abs(ratio):.1e} because "
            "the zeros of the sampled state-space model are ill-conditioned; check the result",
            stacklevel=4,
        )
    # consistency check at a second point
    other = pts[int(np.argsort(dist)[-2])] if pts.size > 1 else point
    check_ss = response(other)
    check_zpk = _discrete_response(zeros, poles, k, np.array([other]))[0]
    if abs(check_ss - check_zpk) > 1e-6 * max(abs(check_ss), 1e-300):
        warn_numerical(
            f"ZPK and state-space responses differ by {abs(check_ss - check_zpk) / abs(check_ss):.1e} "
            "(relative) because the discrete zeros are ill-conditioned",
            stacklevel=4,
        )
    return zeros, k, notes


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
        # magnitude matched; the sign that minimizes the phase error there
        k = float(math.copysign(abs(ratio), ratio.real if ratio.real != 0 else 1.0))
    notes.append(f"gain matched at {_format_hz(f_match)} Hz ({reason})")
    return zd, pd, k, notes, f_match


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


def _faithfulness_warnings(filt: DiscreteFilter) -> None:
    fs = filt.fs
    nyquist = fs / 2
    roots = np.concatenate([filt.analog_poles, filt.analog_zeros])
    corners = sorted({round(float(abs(r)) / (2 * np.pi), 6) for r in roots if abs(r) > 0}, reverse=True)
    for fc in corners:
        if fc >= nyquist:
            warn_numerical(
                f"corner {_format_hz(fc)} Hz is above the Nyquist frequency {_format_hz(nyquist)} Hz "
                f"of fs = {_format_hz(fs)} Hz: no faithful discrete equivalent; simulate at a higher "
                f"rate (because a discrete-time response only exists below fs/2, the {filt.method} "
                "equivalent cannot follow the analog one around that corner)",
                stacklevel=3,
            )
        elif fc > fs / 4:
            analog = filt.analog_response([fc])[0]
            discrete = filt.frequency_response([fc])[0]
            ratio = discrete / analog
            warn_numerical(
                f"corner {_format_hz(fc)} Hz is above fs/4 = {_format_hz(fs / 4)} Hz "
                f"(fs = {_format_hz(fs)} Hz): the {filt.method} equivalent is off by "
                f"{20 * np.log10(abs(ratio)):+.2f} dB and {np.degrees(np.angle(ratio)):+.1f} deg at "
                "that corner because frequency warping and aliasing grow above fs/4; "
                "use a higher sampling rate (or pre-warp at the frequency that matters)",
                stacklevel=3,
            )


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
        _faithfulness_warnings(filt)
    return filt


# ---------------------------------------------------------------------------
# all methods side by side
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class MethodComparison:
    """Error reports of several discretization methods of one analog system.

    Attributes
    ----------
    filters
        ``label -> DiscreteFilter`` (labels ``"tustin"``, ``"tustin@<f> Hz"``, ...).
    reports
        ``label -> DiscretizationErrorReport`` over the same band.
    fs, band
        Sampling rate and band.
    """

    filters: dict[str, DiscreteFilter]
    reports: dict[str, DiscretizationErrorReport]
    fs: float
    band: tuple[float, float]

    def table(self) -> str:
        """Plain-text table: label, max magnitude, phase and group-delay errors."""
        lines = [f"fs = {_format_hz(self.fs)} Hz, band {_format_hz(self.band[0])}-"
                 f"{_format_hz(self.band[1])} Hz",
                 f"{'method':<18} {'max|dB|':>10} {'max|deg|':>10} {'max|dgd| us':>12}"]
        for label, rep in self.reports.items():
            lines.append(f"{label:<18} {rep.max_magnitude_error_db:>10.4g} "
                         f"{rep.max_phase_error_deg:>10.4g} {rep.max_group_delay_error_s * 1e6:>12.4g}")
        return "\n".join(lines)

    def to_csv(self, path: str | Path) -> Path:
        """Write one row per method: ``method,fs,f_lo,f_hi,max_magnitude_error_db,max_phase_error_deg,max_group_delay_error_s``."""
        from circuitlab.io.files import atomic_write_text

        rows = ["method,fs,f_lo,f_hi,max_magnitude_error_db,max_phase_error_deg,max_group_delay_error_s"]
        for label, rep in self.reports.items():
            rows.append(f"{label},{self.fs!r},{self.band[0]!r},{self.band[1]!r},"
                        f"{rep.max_magnitude_error_db!r},{rep.max_phase_error_deg!r},"
                        f"{rep.max_group_delay_error_s!r}")
        return atomic_write_text(path, "\n".join(rows) + "\n")

    def plot(self, ax: Any = None) -> Any:
        """Magnitude error (dB) of every method over the band; return the axes."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        for label, rep in self.reports.items():
            ax.semilogx(rep.freqs, rep.magnitude_error_db, label=label)
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("magnitude error (dB)")
        ax.set_title(f"discrete - analog at fs = {_format_hz(self.fs)} Hz")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        return ax


def compare_methods(
    zeros: ArrayLike,
    poles: ArrayLike,
    gain: float,
    fs: float,
    *,
    band: tuple[float, float],
    methods: Sequence[str] = METHODS,
    prewarp: float | None = None,
    n: int = 400,
    check: bool = True,
) -> MethodComparison:
    """Discretize with every method in ``methods`` and report errors over ``band``.

    Parameters
    ----------
    zeros, poles, gain, fs
        As for :func:`discretize`.
    band
        ``(f_lo, f_hi)`` in Hz for the error reports.
    methods
        Methods to run (default: all of :data:`METHODS`).
    prewarp
        If given, Tustin is run a second time with this pre-warp frequency
        (label ``"tustin@<f> Hz"``).
    n
        Number of frequencies in each report.
    check
        Passed to :func:`discretize` (faithfulness warnings).

    Returns
    -------
    MethodComparison
    """
    filters: dict[str, DiscreteFilter] = {}
    for method in methods:
        filters[method] = discretize(zeros, poles, gain, fs, method=method, check=check)  # type: ignore[arg-type]
        if method == "tustin" and prewarp is not None:
            filters[f"tustin@{_format_hz(prewarp)}Hz"] = discretize(
                zeros, poles, gain, fs, method="tustin", prewarp=prewarp, check=check
            )
    reports = {label: f.error_report(band=band, n=n) for label, f in filters.items()}
    return MethodComparison(filters=filters, reports=reports, fs=float(fs), band=(float(band[0]), float(band[1])))
