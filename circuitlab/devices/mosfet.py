"""MOSFET: ngspice 39's level 1 (Shichman-Hodges) with Meyer's gate capacitances.

Sources: ngspice 39 src/spicelib/devices/mos1/mos1load.c, mos1temp.c, mos1set.c, mos1noi.c,
devsup.c (DEVqmeyer, DEVfetlim, DEVlimvds); P. Antognetti, G. Massobrio, *Semiconductor
Device Modeling with SPICE*, 2nd ed. 1993, ch. 4.  Equations, noise and why each gate charge
is Meyer's capacitance integrated along its own branch: docs/devices.md, "MOSFET".
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from circuitlab.constants import BOLTZMANN
from circuitlab.devices.semiconductor import (admittance_values, read_model_card,
                                              SI_PHYSICS, Physics, bandgap_factors, check_names,
                                              fetlim, flicker, limvds, meyer, model_value, pnjlim,
                                              polarity, series_noise, series_resistors, white)
from circuitlab.errors import NetlistError

__all__ = ["TERMINALS", "INTERNAL", "CONTROLS", "OUTPUTS", "PARAMETER_NAMES", "DEFAULTS",
           "JIT_HELPERS", "evaluate", "limit", "series_resistances", "parameters", "noise",
           "model_parameters", "small_signal", "initial_controls"]

TERMINALS = ("d", "g", "s", "b")
INTERNAL = ("d'", "s'")
#: vgs, vds, vbs (behind RS, RD)
CONTROLS = (("g", "s'"), ("d'", "s'"), ("b", "s'"))
#: channel d'->s', bulk-drain diode b->d', bulk-source diode b->s', Meyer gate-source,
#: gate-drain and gate-bulk branches (charge only)
OUTPUTS = (("d'", "s'"), ("b", "d'"), ("b", "s'"), ("g", "s'"), ("g", "d'"), ("g", "b"))
JIT_HELPERS = ("pnjlim", "fetlim", "limvds", "meyer")

PARAMETER_NAMES = ("type", "gmin", "temperature", "vt", "vbi", "gamma", "phi", "beta",
                   "lambda", "is_drain", "is_source", "vcrit_drain", "vcrit_source",
                   "cbd", "cbdsw", "cbs", "cbssw", "pb", "mj", "mjsw", "depcap",
                   "f2d", "f3d", "f4d", "f2s", "f3s", "f4s", "cox", "cgso", "cgdo", "cgbo",
                   "rd", "rs", "kf", "af", "flicker_area", "m")
(TYPE, GMIN, TEMP, VT, VBI, GAMMA, PHI, BETA, LAMBDA, IS_DRAIN, IS_SOURCE, VCRIT_DRAIN,
 VCRIT_SOURCE, CBD, CBDSW, CBS, CBSSW, PB, MJ, MJSW, DEPCAP, F2D, F3D, F4D, F2S, F3S, F4S,
 COX, CGSO, CGDO, CGBO, RD, RS, KF, AF, FLICKER_AREA, MULT) = range(len(PARAMETER_NAMES))

#: ngspice 39 defaults (mos1set.c, mos1temp.c).  KP = nan means "not on the card": 2e-5, or
#: U0 * 3.9 eps0 / TOX * 1e-4 when TOX is given (mos1temp.c); TOX = 0: no Meyer capacitance.
DEFAULTS: dict[str, float] = {
    "vto": 0.0, "kp": math.nan, "gamma": 0.0, "phi": 0.6, "lambda": 0.0, "rd": 0.0, "rs": 0.0,
    "cbd": 0.0, "cbs": 0.0, "is": 1e-14, "pb": 0.8, "cgso": 0.0, "cgdo": 0.0, "cgbo": 0.0,
    "rsh": 0.0, "cj": 0.0, "mj": 0.5, "cjsw": 0.0, "mjsw": 0.5, "js": 0.0, "tox": 0.0,
    "ld": 0.0, "u0": 600.0, "fc": 0.5, "kf": 0.0, "af": 1.0,
}
_ALIASES = {"vt0": "vto", "uo": "u0", "tref": "tnom"}
_EXTRA = ("type", "level", "tnom", "nmos", "pmos")
_INSTANCE = ("l", "w", "ad", "as", "as_", "pd", "ps", "nrd", "nrs", "m", "off", "gmin", "temp",
             "dtemp")
_EPS_OX = 3.9 * 8.854214871e-12
#: (terminal, internal, row index) of RD and RS (the row holds them divided by m)
_SERIES = (("d", "d'", RD), ("s", "s'", RS))


def _channel(vgs, vds, vbs, p):
    """Channel current in the device's own orientation and its exact partials.

    For ``vds >= 0`` the arguments are (vgs, vds, vbs); for the swapped device (vgd, -vds,
    vbd).  Returns ``(i, di/dvg, di/dvd, di/dvb, von, vdsat)``.
    """
    phi = p[PHI]
    if vbs <= 0.0:
        sarg = math.sqrt(phi - vbs)
        dsarg = -0.5 / sarg
    else:
        root = math.sqrt(phi)
        sarg = root - vbs / (root + root)
        dsarg = -1.0 / (root + root)
        if sarg < 0.0:
            sarg = 0.0
            dsarg = 0.0
    von = p[VBI] * p[TYPE] + p[GAMMA] * sarg
    dvon = p[GAMMA] * dsarg
    vgst = vgs - von
    vdsat = max(vgst, 0.0)
    if vgst <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, von, vdsat
    beta = p[BETA]
    lam = p[LAMBDA]
    betap = beta * (1.0 + lam * vds)
    if vgst <= vds:
        current = betap * vgst * vgst * 0.5
        gm = betap * vgst
        gds = lam * beta * vgst * vgst * 0.5
    else:
        current = betap * vds * (vgst - 0.5 * vds)
        gm = betap * vds
        gds = betap * (vgst - vds) + lam * beta * vds * (vgst - 0.5 * vds)
    return current, gm, gds, -gm * dvon, von, vdsat


def _meyer_at(vgs, vgd, vbs, p):
    """Meyer's ``(cgs, cgd, cgb)`` without overlap at branch voltages (n-channel sense)."""
    vds = vgs - vgd
    if vds >= 0.0:
        result = _channel(vgs, vds, vbs, p)
        return meyer(vgs, vgd, result[4], result[5], p[PHI], p[COX])
    result = _channel(vgd, -vds, vbs - vds, p)
    cgd, cgs, cgb = meyer(vgd, vgs, result[4], result[5], p[PHI], p[COX])
    return cgs, cgd, cgb


# 3-point Gauss-Legendre nodes and weights on [0, 1], used on 48 equal subintervals
_GAUSS_X0, _GAUSS_X1, _GAUSS_X2 = 0.5 - 0.5 * 0.7745966692414834, 0.5, 0.5 + 0.5 * 0.7745966692414834
_GAUSS_W0, _GAUSS_W1 = 5.0 / 18.0, 8.0 / 18.0
_MEYER_PIECES = 48


def _meyer_charge(branch, vgs, vgd, vgb, p):
    """A gate charge whose derivative along its own branch voltage is Meyer's capacitance.

    Branch 0 (g-s), 1 (g-d), 2 (g-b): the capacitance integrated from 0 V to the branch
    voltage with the two other branch voltages held, by composite Gauss-Legendre
    quadrature.  Meyer's capacitances are no charge derivatives, so the other partial
    derivatives of this charge differ from Meyer's zero; a transient that differences
    charges then follows ``C dv`` along each branch, as ngspice integrates it.
    """
    end = vgs if branch == 0 else (vgd if branch == 1 else vgb)
    if end == 0.0:
        return 0.0
    width = end / _MEYER_PIECES
    total = 0.0
    for piece in range(_MEYER_PIECES):
        for point in range(3):
            if point == 0:
                fraction, weight = _GAUSS_X0, _GAUSS_W0
            elif point == 1:
                fraction, weight = _GAUSS_X1, _GAUSS_W1
            else:
                fraction, weight = _GAUSS_X2, _GAUSS_W0
            x = (piece + fraction) * width
            if branch == 0:
                capacitance = _meyer_at(x, vgd, x - vgb, p)[0]
            elif branch == 1:
                capacitance = _meyer_at(vgs, x, vgs - vgb, p)[1]
            else:
                capacitance = _meyer_at(vgs, vgd, vgs - x, p)[2]
            total += weight * capacitance
    return total * width


def evaluate(u, p, c, g, q, cq):
    """The contract's ``evaluate`` (docs/devices.md) of one MOSFET, as ngspice 39 mos1load.c.

    ``g`` is the exact Jacobian (ngspice's gmbs differs for a forward-biased bulk, docs/devices.md).

    Parameters
    ----------
    u, p
        Controls vgs, vds, vbs (V) and the row of :func:`parameters`.
    c, g, q, cq
        Written: currents, ``dc/du``, charges and ``dq/du`` of :data:`OUTPUTS`.
    """
    for k in range(6):
        c[k] = 0.0
        q[k] = 0.0
        for j in range(3):
            g[k, j] = 0.0
            cq[k, j] = 0.0
    t = p[TYPE]
    vgs = t * u[0]
    vds = t * u[1]
    vbs = t * u[2]
    vbd = vbs - vds
    vgd = vgs - vds
    vgb = vgs - vbs
    vt = p[VT]
    gmin = p[GMIN]

    # bulk diodes (a reverse-biased junction is -IS + gmin v below -3 vt, as ngspice)
    for k in range(2):
        v = vbd if k == 0 else vbs
        saturation = p[IS_DRAIN] if k == 0 else p[IS_SOURCE]
        if v <= -3.0 * vt:
            conductance = gmin
            current = gmin * v - saturation
        else:  # 709: ngspice's MAX_EXP_ARG, so that a limited step cannot overflow
            e = math.exp(min(709.0, v / vt))
            conductance = saturation * e / vt + gmin
            current = saturation * (e - 1.0) + gmin * v
        c[k + 1] = t * current
        if k == 0:
            g[1, 2] = conductance
            g[1, 1] = -conductance
        else:
            g[2, 2] = conductance

    if vds >= 0.0:
        current, gm, gds, gmbs, von, vdsat = _channel(vgs, vds, vbs, p)
        c[0] = t * current
        g[0, 0] = gm
        g[0, 1] = gds
        g[0, 2] = gmbs
    else:
        current, gm, gds, gmbs, von, vdsat = _channel(vgd, -vds, vbd, p)
        c[0] = -t * current
        g[0, 0] = -gm
        g[0, 1] = gm + gds + gmbs
        g[0, 2] = -gmbs

    # bulk junction charges
    pb = p[PB]
    for k in range(2):
        v = vbd if k == 0 else vbs
        bottom = p[CBD] if k == 0 else p[CBS]
        side = p[CBDSW] if k == 0 else p[CBSSW]
        if bottom == 0.0 and side == 0.0:
            continue
        if v < p[DEPCAP]:
            arg = 1.0 - v / pb
            sarg = math.exp(-p[MJ] * math.log(arg))
            sargsw = math.exp(-p[MJSW] * math.log(arg))
            charge = pb * (bottom * (1.0 - arg * sarg) / (1.0 - p[MJ])
                           + side * (1.0 - arg * sargsw) / (1.0 - p[MJSW]))
            capacitance = bottom * sarg + side * sargsw
        else:
            f2 = p[F2D] if k == 0 else p[F2S]
            f3 = p[F3D] if k == 0 else p[F3S]
            f4 = p[F4D] if k == 0 else p[F4S]
            charge = f4 + v * (f2 + v * f3 / 2.0)
            capacitance = f2 + f3 * v
        if k == 0:
            q[1] = t * charge
            cq[1, 2] = capacitance
            cq[1, 1] = -capacitance
        else:
            q[2] = t * charge
            cq[2, 2] = capacitance

    # Meyer gate capacitances (swapped roles for vds < 0) plus the overlaps
    if vds >= 0.0:
        cgs, cgd, cgb = meyer(vgs, vgd, von, vdsat, p[PHI], p[COX])
    else:
        cgd, cgs, cgb = meyer(vgd, vgs, von, vdsat, p[PHI], p[COX])
    cgs += p[CGSO]
    cgd += p[CGDO]
    cgb += p[CGBO]
    q[3] = t * p[CGSO] * vgs
    q[4] = t * p[CGDO] * vgd
    q[5] = t * p[CGBO] * vgb
    if p[COX] > 0.0:
        q[3] += t * _meyer_charge(0, vgs, vgd, vgb, p)
        q[4] += t * _meyer_charge(1, vgs, vgd, vgb, p)
        q[5] += t * _meyer_charge(2, vgs, vgd, vgb, p)
    cq[3, 0] = cgs
    cq[4, 0] = cgd
    cq[4, 1] = -cgd
    cq[5, 0] = cgb
    cq[5, 2] = -cgb


def _von(vgs, vds, vbs, p):
    if vds >= 0.0:
        return _channel(vgs, vds, vbs, p)[4]
    return _channel(vgs - vds, -vds, vbs - vds, p)[4]


def limit(u_new, u_old, p, out):
    """ngspice's MOS1 limiting: fetlim on vgs (or vgd), limvds on vds, pnjlim on vbs (or vbd).

    fetlim centres on ``von`` at the previous iterate, as ngspice stores it.  True if pnjlim
    limited.

    Parameters
    ----------
    u_new, u_old
        Controls of the Newton step and of the previous iterate (V).
    p, out
        Parameter row; the controls to use (written, V).
    """
    t = p[TYPE]
    vgs = t * u_new[0]
    vds = t * u_new[1]
    vbs = t * u_new[2]
    vgs_old = t * u_old[0]
    vds_old = t * u_old[1]
    vbs_old = t * u_old[2]
    von = _von(vgs_old, vds_old, vbs_old, p)
    vgd = vgs - vds
    vgd_old = vgs_old - vds_old
    if vds_old >= 0.0:
        vgs = fetlim(vgs, vgs_old, von)
        vds = vgs - vgd
        vds = limvds(vds, vds_old)
    else:
        vgd = fetlim(vgd, vgd_old, von)
        vds = vgs - vgd
        vds = -limvds(-vds, -vds_old)
        vgs = vgd + vds
    if vds >= 0.0:
        vbs, limited = pnjlim(vbs, vbs_old, p[VT], p[VCRIT_SOURCE])
    else:
        vbd, limited = pnjlim(vbs - vds, vbs_old - vds_old, p[VT], p[VCRIT_DRAIN])
        vbs = vbd + vds
    out[0] = t * vgs
    out[1] = t * vds
    out[2] = t * vbs
    return limited


def series_resistances(p) -> tuple[tuple[str, str, float], ...]:
    """RD and RS per device (the row holds them divided by m, as ngspice).

    Parameters
    ----------
    p
        Parameter row.

    Examples
    --------
    >>> series_resistances(parameters({"rd": 10.0, "rsh": 4.0}, {"nrs": 3.0, "m": 2.0}, 27.0, 27.0))
    (('d', "d'", 5.0), ('s', "s'", 6.0))
    """
    return series_resistors(p, _SERIES)


def parameters(model: Mapping[str, object], instance: Mapping[str, object], temperature: float,
               nominal: float, *, physics: Physics = SI_PHYSICS) -> np.ndarray:
    """The parameter row of one MOSFET at ``temperature`` (degC), model measured at ``nominal``.

    NSUB, NSS, TPG (threshold and gamma from doping) are not supported.

    Parameters
    ----------
    model
        Card values by lower-case name (missing ones at :data:`DEFAULTS`), ``type`` +1/-1 or
        ``"nmos"``/``"pmos"``; ``tnom`` overrides ``nominal``.
    instance
        ``l``, ``w`` (default 100 um, as ngspice), ``ad``, ``as``, ``pd``, ``ps``, ``nrd``,
        ``nrs``, ``m``, ``gmin`` (default 1e-12 S), ``temp``/``dtemp``.
    temperature, nominal
        Circuit and nominal temperatures (degC).
    physics
        Constants k, q (docs/devices.md, "The contract").

    Returns
    -------
    numpy.ndarray
        The row of :data:`PARAMETER_NAMES`.
    """
    card = {_ALIASES.get(k.lower(), k.lower()): v for k, v in model.items()}
    instance = {("as" if key == "as_" else key): value for key, value in instance.items()}
    check_names(card, DEFAULTS, _EXTRA, "MOSFET", "model")
    check_names(instance, {}, _INSTANCE, "MOSFET", "instance")
    value = {name: model_value(card, DEFAULTS, name) for name in DEFAULTS}
    t = polarity(card, ("nmos",), ("pmos",), "MOSFET")
    inst = {name: float(instance.get(name, default))  # type: ignore[arg-type]
            for name, default in (("l", 1e-4), ("w", 1e-4), ("ad", 0.0), ("as", 0.0),
                                  ("pd", 0.0), ("ps", 0.0), ("nrd", 1.0), ("nrs", 1.0),
                                  ("m", 1.0))}
    if not value["phi"] > 0.0:
        raise NetlistError(f"MOSFET model: PHI must be positive, got {value['phi']:g}")
    for name in ("rd", "rs", "cbd", "cbs", "is", "cj", "cjsw", "js", "tox", "kf", "lambda",
                 "cgso", "cgdo", "cgbo", "rsh"):
        if value[name] < 0.0:
            raise NetlistError(f"MOSFET model: {name.upper()} must not be negative, "
                               f"got {value[name]:g}")
    m = inst["m"]
    leff = inst["l"] - 2.0 * value["ld"]
    if not leff > 0.0 or not inst["w"] > 0.0 or not m > 0.0:
        raise NetlistError(f"MOSFET: L - 2 LD, W and m must be positive (got L={inst['l']:g}, "
                           f"LD={value['ld']:g}, W={inst['w']:g}, m={m:g})")
    tnom = float(card.get("tnom", nominal)) + 273.15  # type: ignore[arg-type]
    if "temp" in instance:
        kelvin = float(instance["temp"]) + 273.15  # type: ignore[arg-type]
    else:
        kelvin = float(temperature) + float(instance.get("dtemp", 0.0)) + 273.15  # type: ignore[arg-type]
    if not kelvin > 0.0 or not tnom > 0.0:
        raise NetlistError("MOSFET: temperatures must be above absolute zero")

    cox_area = _EPS_OX / value["tox"] if value["tox"] > 0.0 else 0.0
    kp = value["kp"]
    if math.isnan(kp):
        kp = value["u0"] * cox_area * 1e-4 if cox_area > 0.0 else 2e-5
    vt, egfet, pbfact = bandgap_factors(kelvin, physics)
    vtnom, egfet1, pbfact1 = bandgap_factors(tnom, physics)
    fact1 = tnom / 300.15
    fact2 = kelvin / 300.15
    ratio = kelvin / tnom
    phio = (value["phi"] - pbfact1) / fact1
    phi = fact2 * phio + pbfact
    vbi = (value["vto"] - t * value["gamma"] * math.sqrt(value["phi"]) + 0.5 * (egfet1 - egfet)
           + t * 0.5 * (phi - value["phi"]))
    scale = math.exp(-egfet / vt + egfet1 / vtnom)
    sat = value["is"] * scale
    sat_density = value["js"] * scale
    pbo = (value["pb"] - pbfact1) / fact1
    gmaold = (value["pb"] - pbo) / pbo
    mj, mjsw = value["mj"], value["mjsw"]
    bottom_factor = 1.0 / (1.0 + mj * (4e-4 * (tnom - 300.15) - gmaold))
    side_factor = 1.0 / (1.0 + mjsw * (4e-4 * (tnom - 300.15) - gmaold))
    pb = fact2 * pbo + pbfact
    gmanew = (pb - pbo) / pbo
    bottom_factor *= 1.0 + mj * (4e-4 * (kelvin - 300.15) - gmanew)
    side_factor *= 1.0 + mjsw * (4e-4 * (kelvin - 300.15) - gmanew)
    fc = value["fc"]
    depcap = fc * pb

    row = np.zeros(len(PARAMETER_NAMES))
    row[TYPE] = t
    row[GMIN] = float(instance.get("gmin", 1e-12))  # type: ignore[arg-type]
    row[TEMP] = kelvin
    row[VT] = vt
    row[VBI] = vbi
    row[GAMMA] = value["gamma"]
    row[PHI] = phi
    row[BETA] = kp / (ratio * math.sqrt(ratio)) * m * inst["w"] / leff
    row[LAMBDA] = value["lambda"]
    if sat_density == 0.0 or inst["ad"] == 0.0 or inst["as"] == 0.0:
        row[IS_DRAIN] = row[IS_SOURCE] = m * sat
        row[VCRIT_DRAIN] = row[VCRIT_SOURCE] = vt * math.log(vt / (math.sqrt(2.0) * m * sat))
    else:
        row[IS_DRAIN] = m * sat_density * inst["ad"]
        row[IS_SOURCE] = m * sat_density * inst["as"]
        row[VCRIT_DRAIN] = vt * math.log(vt / (math.sqrt(2.0) * row[IS_DRAIN]))
        row[VCRIT_SOURCE] = vt * math.log(vt / (math.sqrt(2.0) * row[IS_SOURCE]))
    arg = 1.0 - fc
    sarg = math.exp(-mj * math.log(arg))
    sargsw = math.exp(-mjsw * math.log(arg))
    for side_name, area_name, perimeter_name, bottom_index, side_index, f2i, f3i, f4i in (
            ("cbd", "ad", "pd", CBD, CBDSW, F2D, F3D, F4D),
            ("cbs", "as", "ps", CBS, CBSSW, F2S, F3S, F4S)):
        # ngspice: CBD/CBS when given, else CJ * AD/AS (a zero value counts as not given)
        if value[side_name] > 0.0:
            cz = value[side_name] * bottom_factor * m
        else:
            cz = value["cj"] * bottom_factor * m * inst[area_name]
        czsw = value["cjsw"] * side_factor * inst[perimeter_name] * m
        row[bottom_index] = cz
        row[side_index] = czsw
        row[f2i] = (cz * (1.0 - fc * (1.0 + mj)) * sarg / arg
                    + czsw * (1.0 - fc * (1.0 + mjsw)) * sargsw / arg)
        row[f3i] = cz * mj * sarg / arg / pb + czsw * mjsw * sargsw / arg / pb
        row[f4i] = (cz * pb * (1.0 - arg * sarg) / (1.0 - mj)
                    + czsw * pb * (1.0 - arg * sargsw) / (1.0 - mjsw)
                    - row[f3i] / 2.0 * depcap * depcap - depcap * row[f2i])
    row[PB] = pb
    row[MJ] = mj
    row[MJSW] = mjsw
    row[DEPCAP] = depcap
    row[COX] = cox_area * leff * m * inst["w"]
    row[CGSO] = value["cgso"] * m * inst["w"]
    row[CGDO] = value["cgdo"] * m * inst["w"]
    row[CGBO] = value["cgbo"] * m * leff
    if value["rd"] > 0.0:
        row[RD] = value["rd"] / m
    elif value["rsh"] > 0.0:
        row[RD] = value["rsh"] * inst["nrd"] / m
    if value["rs"] > 0.0:
        row[RS] = value["rs"] / m
    elif value["rsh"] > 0.0:
        row[RS] = value["rsh"] * inst["nrs"] / m
    row[KF] = value["kf"]
    row[AF] = value["af"]
    cox_noise = cox_area if cox_area > 0.0 else _EPS_OX / 1e-7
    row[FLICKER_AREA] = inst["w"] * m * leff * cox_noise * cox_noise
    row[MULT] = m
    return row


def noise(u, p, c, g) -> list:
    """The contract's ``noise`` as ngspice's mos1noi.c: RD, RS, the channel and flicker.

    Parameters
    ----------
    u, p
        Controls (V) and parameter row at the operating point.
    c, g
        Currents (A) and ``dc/du`` (S) of :func:`evaluate` there.
    """
    four_kt = 4.0 * BOLTZMANN * float(p[TEMP])
    sources = series_noise(p, _SERIES, four_kt)
    gm = abs(float(g[0, 0]))
    sources.append((("d'", "s'"), "thermal", white(four_kt * 2.0 / 3.0 * gm)))
    if p[KF] > 0.0:
        drain = abs(float(c[0] - c[1]))
        sources.append((("d'", "s'"), "flicker", flicker(
            float(p[KF]) * max(drain, 1e-38) ** float(p[AF]) / float(p[FLICKER_AREA]))))
    return sources


def model_parameters(circuit, name: str, *, element: str | None = None, env=None,
                     origin=None) -> dict[str, object]:
    """The ``.model`` card ``name`` (type word ``nmos``/``pmos``) as :func:`parameters` reads it.

    Parameters
    ----------
    circuit, name
        The circuit holding the ``.model`` cards, and the model name.
    element, env, origin
        Element path, ``.param`` values and element location (messages, expressions).

    Returns
    -------
    dict
        Lower-case values (ngspice's aliases resolved) plus ``type`` (+1/-1).

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> circuit = Circuit.from_spice("t\\nM1 d g 0 0 pmod\\n.model pmod pmos vt0=-0.7 kp=50u\\n")
    >>> values = model_parameters(circuit, "pmod")
    >>> values["type"], values["vto"], values["kp"]  # VT0: ngspice's alias of VTO
    (-1.0, -0.7, 5e-05)
    """
    return read_model_card(circuit, name, DEFAULTS, _ALIASES, {"nmos": 1.0, "pmos": -1.0}, "MOSFET",
                           element=element, env=env or {}, origin=origin)


def small_signal(g, cq, p) -> dict:
    """The AC stamp (:func:`~circuitlab.devices.semiconductor.admittance_values`).

    Parameters
    ----------
    g, cq, p
        ``dc/du`` (S), ``dq/du`` (F) of :func:`evaluate` at the operating point; parameter row.

    Examples
    --------
    >>> row = parameters({"vto": 0.0, "kp": 2e-5}, {}, 27.0, 27.0)
    >>> c, g, q, cq = np.zeros(6), np.zeros((6, 3)), np.zeros(6), np.zeros((6, 3))
    >>> evaluate(np.array([1.0, 2.0, 0.0]), row, c, g, q, cq)  # vgs = 1 V, vds = 2 V: saturation
    >>> round(small_signal(g, cq, row)["G0_1"], 12)  # gm = KP W/L (vgs - VTO), drain row, gate column
    2e-05
    """
    import sys

    return admittance_values(sys.modules[__name__], g, cq, p)


def initial_controls(p, out) -> bool:
    """ngspice's first iterate (MODEINITJCT): vgs at the threshold, vds = 0, vbs = -1 V; True.

    Voltages in the n-channel sense.

    Parameters
    ----------
    p, out
        Parameter row; the first controls (written, V).

    Examples
    --------
    >>> out = np.zeros(3)
    >>> initial_controls(parameters({"vto": 0.7}, {}, 27.0, 27.0), out), out
    (True, array([ 0.7,  0. , -1. ]))
    """
    t = p[TYPE]
    out[0] = p[VBI] + t * p[GAMMA] * math.sqrt(p[PHI])
    out[1] = 0.0
    out[2] = -t
    return True
