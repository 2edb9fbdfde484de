"""Device equations of the nonlinear elements, as plain scalar functions.

The same functions serve the DC solver (called from Python) and the
transient kernel (compiled by numba in :mod:`circuitlab.analysis.tran_kernel`),
so both engines share one definition of every device.

Every nonlinear element is one *port*: a controlling voltage ``u`` (the
difference of two unknowns) and one output ``c(u)`` injected into the MNA
right-hand side with fixed coefficients.  Kinds:

``DIODE``
    junction current from anode (behind RS) to cathode; ngspice level 1
    (forward exponential, reverse ``-IS (1 + (3 vte / (e u))^3)``, breakdown
    exponential), plus ``gmin`` in parallel; charge ``TT * i + depletion``.
``DRIVE``
    op-amp input stage ``Imax tanh(u / Vlin)`` (slew-rate limit).
``CLAMP``
    op-amp output-swing clamp ``Gc (max(u - vmax, 0) + min(u - vmin, 0))``.
"""

from __future__ import annotations

import math

__all__ = [
    "DIODE", "DRIVE", "CLAMP", "KIND_NAMES", "PARAMETER_COUNT",
    "diode_current", "diode_charge", "pnjlim", "limit_port", "drive_current", "clamp_current",
    "evaluate_port",
]

DIODE = 0
DRIVE = 1
CLAMP = 2
KIND_NAMES = ("diode", "op-amp input stage", "op-amp output clamp")

#: width of the per-port parameter rows
PARAMETER_COUNT = 12
# diode row: is, vte, bv, gmin, cjo, vj, m, tt, fc, f1, f2, f3 ; vcrit kept separately
# drive row: imax, vlin ; clamp row: vmax, vmin, gc

EXP_LIMIT = 80.0


def _exp(x: float) -> float:
    """exp(x), continued linearly above EXP_LIMIT so Newton never overflows."""
    if x > EXP_LIMIT:
        e = math.exp(EXP_LIMIT)
        return e * (1.0 + x - EXP_LIMIT)
    return math.exp(x)


def _dexp(x: float) -> float:
    if x > EXP_LIMIT:
        return math.exp(EXP_LIMIT)
    return math.exp(x)


def diode_current(u: float, saturation: float, vte: float, breakdown: float, gmin: float):
    """Junction current and conductance ``(i, g, i_no_gmin, g_no_gmin)`` at voltage ``u``."""
    if u >= -3.0 * vte:
        e = _exp(u / vte)
        current = saturation * (e - 1.0)
        conductance = saturation * _dexp(u / vte) / vte
    elif u >= -breakdown:
        arg = 3.0 * vte / (u * math.e)
        arg = arg * arg * arg
        current = -saturation * (1.0 + arg)
        conductance = saturation * 3.0 * arg / u
    else:
        x = -(breakdown + u) / vte
        e = _exp(x)
        current = -saturation * e
        conductance = saturation * _dexp(x) / vte
    return current + gmin * u, conductance + gmin, current, conductance


def diode_charge(u: float, current: float, conductance: float, cjo: float, vj: float, m: float,
                 tt: float, fc: float, f1: float, f2: float, f3: float):
    """Junction charge and capacitance ``(q, c)``; ``current``/``conductance`` exclude gmin."""
    q = tt * current
    c = tt * conductance
    if cjo > 0.0:
        depletion_limit = fc * vj
        if u < depletion_limit:
            arg = 1.0 - u / vj
            sarg = math.exp(-m * math.log(arg))
            q += vj * cjo * (1.0 - arg * sarg) / (1.0 - m)
            c += cjo * sarg
        else:
            czof2 = cjo / f2
            q += cjo * f1 + czof2 * (f3 * (u - depletion_limit)
                                     + m / (vj + vj) * (u * u - depletion_limit * depletion_limit))
            c += czof2 * (f3 + m * u / vj)
    return q, c


def pnjlim(new: float, old: float, vt: float, vcrit: float):
    """SPICE junction-voltage limiting of a Newton update (DEVpnjlim): ``(value, limited)``."""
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


def limit_port(kind: int, new: float, old: float, row, vcrit: float):
    """Limit a Newton update of a port voltage: junctions use pnjlim (also in breakdown)."""
    if kind != DIODE:
        return new, False
    vte = row[1]
    breakdown = row[2]
    if breakdown < 1e300 and new < min(0.0, -breakdown + 10.0 * vte):
        value, limited = pnjlim(-(new + breakdown), -(old + breakdown), vte, vcrit)
        return -(value + breakdown), limited
    return pnjlim(new, old, vte, vcrit)


def drive_current(u: float, imax: float, vlin: float):
    """Op-amp input-stage current ``imax tanh(u / vlin)`` and its derivative."""
    t = math.tanh(u / vlin)
    return imax * t, imax / vlin * (1.0 - t * t)


def clamp_current(u: float, vmax: float, vmin: float, gc: float):
    """Output-swing clamp current and its derivative."""
    if u > vmax:
        return gc * (u - vmax), gc
    if u < vmin:
        return gc * (u - vmin), gc
    return 0.0, 0.0


def evaluate_port(kind: int, u: float, row) -> tuple:
    """``(c, dc/du, q, dq/du)`` of one port of ``kind`` with parameter ``row``."""
    if kind == DIODE:
        i, g, i0, g0 = diode_current(u, row[0], row[1], row[2], row[3])
        q, c = diode_charge(u, i0, g0, row[4], row[5], row[6], row[7], row[8], row[9], row[10],
                            row[11])
        return i, g, q, c
    if kind == DRIVE:
        i, g = drive_current(u, row[0], row[1])
        return i, g, 0.0, 0.0
    i, g = clamp_current(u, row[0], row[1], row[2])
    return i, g, 0.0, 0.0
