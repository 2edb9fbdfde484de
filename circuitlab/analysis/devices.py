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
    """Junction current and conductance ``(i, g, i_no_gmin, g_no_gmin)`` at voltage ``u``.

    ngspice level 1: ``IS (exp(u/vte) - 1)`` for ``u >= -3 vte``, then the
    reverse law ``-IS (1 + (3 vte / (e u))^3)`` down to ``-breakdown``, then
    the breakdown exponential ``-IS exp(-(breakdown + u) / vte)``; the
    exponentials continue linearly above ``exp(80)`` so Newton never
    overflows.  ``gmin`` is added in parallel.

    Parameters
    ----------
    u
        Junction voltage, anode minus cathode (V), behind the series resistance.
    saturation
        Saturation current IS, area-scaled (A).
    vte
        Emission voltage ``N kT/q`` (V).
    breakdown
        Effective reverse breakdown voltage (V, positive; ``inf``: none), as
        :meth:`~circuitlab.models.diodes.DiodeModel.instance` matches it to IBV.
    gmin
        Conductance in parallel with the junction (S).

    Returns
    -------
    (i, g, i_no_gmin, g_no_gmin)
        Current (A) from anode to cathode and its derivative ``di/du`` (S),
        with and without the ``gmin`` term.

    Examples
    --------
    >>> i, g, _, _ = diode_current(0.6, 1e-14, 0.025, math.inf, 0.0)
    >>> math.isclose(i, 1e-14 * math.expm1(0.6 / 0.025)), math.isclose(g, (i + 1e-14) / 0.025)
    (True, True)
    """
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
    """Junction charge and capacitance ``(q, c)``; ``current``/``conductance`` exclude gmin.

    Diffusion charge ``TT i`` plus the SPICE depletion charge: below
    ``fc vj`` it is ``CJO VJ (1 - (1 - u/VJ)^(1-M)) / (1 - M)``, above it the
    linear-capacitance extension ngspice uses (``f1``, ``f2``, ``f3``).

    Parameters
    ----------
    u
        Junction voltage (V).
    current, conductance
        Junction current (A) and ``di/du`` (S) at ``u`` without gmin (the
        last two values of :func:`diode_current`).
    cjo
        Zero-bias depletion capacitance, area-scaled (F); 0 disables the
        depletion charge.
    vj
        Junction potential VJ (V).
    m
        Grading coefficient M (``0 <= m < 1``).
    tt
        Transit time TT (s).
    fc
        Forward-bias depletion coefficient FC (``0 <= fc < 1``).
    f1, f2, f3
        SPICE constants of the forward extension:
        ``f1 = VJ (1 - (1 - FC)^(1-M)) / (1 - M)`` (V), ``f2 = (1 - FC)^(1+M)``,
        ``f3 = 1 - FC (1 + M)``, as
        :meth:`~circuitlab.models.diodes.DiodeModel.instance` computes them.

    Returns
    -------
    (q, c)
        Charge (C) and capacitance ``dq/du`` (F).

    Examples
    --------
    At ``u = -3 V`` with VJ = 1 V, M = 0.5: ``C = CJO (1 - u/VJ)^-M = CJO / 2``
    and ``q = CJO VJ (1 - 4^0.5) / 0.5 = -2 CJO VJ``:

    >>> diode_charge(-3.0, 0.0, 0.0, 4e-12, 1.0, 0.5, 0.0, 0.5, 0.0, 0.0, 0.0)
    (-8e-12, 2e-12)
    """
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


def limit_port(kind: int, new: float, old: float, row, vcrit: float):
    """Limit a Newton update of a port voltage: junctions use pnjlim (also in breakdown).

    Op-amp ports (:data:`DRIVE`, :data:`CLAMP`) are not limited.  In the
    breakdown region (``new < min(0, -bv + 10 vte)``) :func:`pnjlim` acts on
    the mirrored voltage ``-(u + bv)``.

    Parameters
    ----------
    kind
        Port kind: :data:`DIODE`, :data:`DRIVE` or :data:`CLAMP`.
    new, old
        Proposed and previous controlling voltage of the port (V).
    row
        The port's parameter row (:data:`PARAMETER_COUNT` floats; for a
        diode ``vte`` at index 1 and the breakdown voltage at index 2).
    vcrit
        Critical voltage of the junction for :func:`pnjlim` (V).

    Returns
    -------
    (value, limited)
        The voltage to use (V) and whether it was limited.

    Examples
    --------
    >>> limit_port(DRIVE, 5.0, 0.0, [1e-3, 0.1] + [0.0] * 10, 0.7)
    (5.0, False)
    """
    if kind != DIODE:
        return new, False
    vte = row[1]
    breakdown = row[2]
    if breakdown < 1e300 and new < min(0.0, -breakdown + 10.0 * vte):
        value, limited = pnjlim(-(new + breakdown), -(old + breakdown), vte, vcrit)
        return -(value + breakdown), limited
    return pnjlim(new, old, vte, vcrit)


def drive_current(u: float, imax: float, vlin: float):
    """Op-amp input-stage current ``imax tanh(u / vlin)`` and its derivative.

    Parameters
    ----------
    u
        Differential input voltage ``v+ - v-`` (V).
    imax
        Largest stage current (A): ``SR Cp``, which sets the slew rate.
    vlin
        Input voltage of the linear range (V); the small-signal
        transconductance is ``imax / vlin`` (S).

    Returns
    -------
    (i, di/du)
        Current (A) and transconductance (S).

    Examples
    --------
    >>> drive_current(0.0, 1e-3, 0.1)
    (0.0, 0.01)
    """
    t = math.tanh(u / vlin)
    return imax * t, imax / vlin * (1.0 - t * t)


def clamp_current(u: float, vmax: float, vmin: float, gc: float):
    """Output-swing clamp current and its derivative.

    ``gc (u - vmax)`` above ``vmax``, ``gc (u - vmin)`` below ``vmin``, zero
    in between.

    Parameters
    ----------
    u
        Op-amp output voltage (V).
    vmax, vmin
        Output swing limits (V), ``vmin < vmax``.
    gc
        Clamp conductance (S) outside the limits.

    Returns
    -------
    (i, di/du)
        Current (A) and conductance (S).

    Examples
    --------
    >>> clamp_current(14.0, 13.5, -13.5, 2.0), clamp_current(0.0, 13.5, -13.5, 2.0)
    ((1.0, 2.0), (0.0, 0.0))
    """
    if u > vmax:
        return gc * (u - vmax), gc
    if u < vmin:
        return gc * (u - vmin), gc
    return 0.0, 0.0


def evaluate_port(kind: int, u: float, row) -> tuple:
    """``(c, dc/du, q, dq/du)`` of one port of ``kind`` with parameter ``row``.

    Parameters
    ----------
    kind
        Port kind: :data:`DIODE`, :data:`DRIVE` or :data:`CLAMP`.
    u
        Controlling voltage of the port (V).
    row
        The port's :data:`PARAMETER_COUNT` parameters: for a diode ``is, vte,
        bv, gmin, cjo, vj, m, tt, fc, f1, f2, f3`` (see :func:`diode_current`
        and :func:`diode_charge`), for the input stage ``imax, vlin``, for the
        clamp ``vmax, vmin, gc``.

    Returns
    -------
    (c, dc/du, q, dq/du)
        Port current (A), its derivative (S), charge (C) and capacitance (F);
        the op-amp ports hold no charge.

    Examples
    --------
    >>> evaluate_port(CLAMP, -14.0, [13.5, -13.5, 2.0] + [0.0] * 9)
    (-1.0, 2.0, 0.0, 0.0)
    """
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
