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
* With a band of interest (``discretize(..., band=(lo, hi))``; ``compare_methods``
  and ``circuitlab c2d`` pass theirs), a corner whose own pole or zero changes
  the magnitude response over the band by less than 0.01 dB
  (:data:`~circuitlab.dsp.discretize.methods.BAND_EFFECT_THRESHOLD_DB`; an
  op-amp's 3 MHz closed-loop pole under 1 Hz - 10 kHz) does not warn; it is
  named in an info note of :attr:`DiscreteFilter.notes`.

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

# Method (the type alias of the method= option) stays importable from here as before; as
# before, it is not in __all__ (imported below from methods).
from circuitlab.dsp.discretize.comparison import MethodComparison, compare_methods
from circuitlab.dsp.discretize.methods import METHODS, discretize
from circuitlab.dsp.discretize.methods import Method as Method
from circuitlab.dsp.discretize.responses import (
    analog_frequency_response,
    analog_group_delay,
)
from circuitlab.dsp.discretize.results import DiscreteFilter, DiscretizationErrorReport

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
