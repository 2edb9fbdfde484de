"""Shared pn-junction arithmetic of the device modules: a bounded exponential and SPICE pnjlim.

Plain scalar Python that numba compiles into the transient kernel
(:mod:`circuitlab.analysis.tran_kernel`) and that the DC solver calls directly.
"""

from __future__ import annotations

import math

__all__ = ["EXP_LIMIT", "exp_limited", "dexp_limited", "pnjlim"]

EXP_LIMIT = 80.0


def exp_limited(x: float) -> float:
    """exp(x), continued linearly above EXP_LIMIT so Newton never overflows.

    Parameters
    ----------
    x
        Exponent.

    Examples
    --------
    >>> exp_limited(EXP_LIMIT + 1.0) == 2.0 * math.exp(EXP_LIMIT)
    True
    """
    if x > EXP_LIMIT:
        e = math.exp(EXP_LIMIT)
        return e * (1.0 + x - EXP_LIMIT)
    return math.exp(x)


def dexp_limited(x: float) -> float:
    """Derivative of :func:`exp_limited`.

    Parameters
    ----------
    x
        Exponent.

    Examples
    --------
    >>> dexp_limited(EXP_LIMIT + 5.0) == math.exp(EXP_LIMIT)
    True
    """
    if x > EXP_LIMIT:
        return math.exp(EXP_LIMIT)
    return math.exp(x)


def pnjlim(new: float, old: float, vt: float, vcrit: float):
    """SPICE junction-voltage limiting of a Newton update (DEVpnjlim): ``(value, limited)``.

    Above ``vcrit`` a step larger than ``2 vt`` is replaced by a logarithmic
    one, ``old + vt ln(1 + (new - old) / vt)`` (``vt ln(new / vt)`` from
    ``old <= 0``), so the exponential current cannot overflow; a negative
    ``new`` is kept above ``-old - 1`` (from ``old > 0``) or ``2 old - 1``.

    Parameters
    ----------
    new
        Junction voltage proposed by the Newton step (V).
    old
        Junction voltage of the previous iterate (V).
    vt
        Emission voltage ``N kT/q`` of the junction (V).
    vcrit
        Critical voltage ``vt ln(vt / (sqrt(2) IS))`` (V), above which steps
        are limited.

    Returns
    -------
    (value, limited)
        The voltage to use (V) and whether it differs from ``new``.

    Examples
    --------
    >>> value, limited = pnjlim(5.0, 0.6, 0.025, 0.7)
    >>> math.isclose(value, 0.6 + 0.025 * math.log(1 + 4.4 / 0.025)), limited
    (True, True)
    >>> pnjlim(0.65, 0.6, 0.025, 0.7)
    (0.65, False)
    """
    if new > vcrit and abs(new - old) > vt + vt:
        if old > 0.0:
            arg = 1.0 + (new - old) / vt
            if arg > 0.0:
                return old + vt * math.log(arg), True
            return vcrit, True
        return vt * math.log(new / vt), True
    if new < 0.0:
        if old > 0.0:
            arg = -old - 1.0
        else:
            arg = 2.0 * old - 1.0
        if new < arg:
            return arg, True
    return new, False
