"""The state-space route of the ZOH, FOH and impulse-invariance methods.

A balanced real state-space realization is built section by section from the
analog roots, sampled in delta form (``w = (z - 1) / T``), and converted back
to a discrete ZPK: the zeros are the transmission zeros of the sampled model
(Rosenbrock pencil, polished by an Ehrlich-Aberth iteration), the gain is
matched on the unit circle.  All functions are private helpers of
:func:`circuitlab.dsp.discretize.discretize`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from circuitlab.dsp.discretize.responses import _discrete_response
from circuitlab.errors import SpecificationError, warn_numerical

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
