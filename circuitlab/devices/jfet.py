"""Junction FET: ngspice 39's JFET level 1 (Shichman-Hodges with the Sydney University B term).

Sources: ngspice 39 src/spicelib/devices/jfet/jfetload.c, jfettemp.c, jfetset.c, jfetnoi.c;
P. Antognetti, G. Massobrio, *Semiconductor Device Modeling with SPICE*, 2nd ed. 1993, ch. 3.
Equations and noise sources: docs/devices.md, "JFET".  ``d'`` and ``s'`` are the internal
nodes behind RD and RS.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from circuitlab.constants import BOLTZMANN
from circuitlab.devices.semiconductor import (admittance_values, read_model_card,
                                              SI_PHYSICS, Physics, bandgap_factors, check_names,
                                              fetlim, flicker, junction_temperature, model_value,
                                              pnjlim, polarity, series_noise, series_resistors,
                                              white)
from circuitlab.errors import NetlistError

__all__ = ["TERMINALS", "INTERNAL", "CONTROLS", "OUTPUTS", "PARAMETER_NAMES", "DEFAULTS",
           "JIT_HELPERS", "evaluate", "limit", "series_resistances", "parameters", "noise",
           "model_parameters", "small_signal", "initial_controls"]

TERMINALS = ("d", "g", "s")
INTERNAL = ("d'", "s'")
#: vgs, vgd (behind RS, RD)
CONTROLS = (("g", "s'"), ("g", "d'"))
#: channel d'->s', gate-source junction g->s', gate-drain junction g->d'
OUTPUTS = (("d'", "s'"), ("g", "s'"), ("g", "d'"))
JIT_HELPERS = ("pnjlim", "fetlim")

PARAMETER_NAMES = ("type", "m", "gmin", "temperature", "vt", "vto", "beta", "lambda", "b",
                   "bfac", "is", "cgs", "cgd", "pb", "fc", "f1", "f2", "f3", "vcrit",
                   "rd", "rs", "kf", "af", "gdsnoi", "nlev")
(TYPE, M, GMIN, TEMP, VT, VTO, BETA, LAMBDA, B, BFAC, IS, CGS, CGD, PB, FC, F1, F2, F3, VCRIT,
 RD, RS, KF, AF, GDSNOI, NLEV) = range(len(PARAMETER_NAMES))

#: ngspice 39 defaults (jfetset.c).  XTI: ngspice documents 3 but applies the
#: (T/TNOM)^XTI factor only when XTI is on the card (jfettemp.c), so the effective
#: default is 0.
DEFAULTS: dict[str, float] = {
    "vto": -2.0, "beta": 1e-4, "lambda": 0.0, "rd": 0.0, "rs": 0.0, "cgs": 0.0, "cgd": 0.0,
    "pb": 1.0, "is": 1e-14, "fc": 0.5, "b": 1.0, "tcv": 0.0, "vtotc": math.nan, "bex": 0.0,
    "betatce": math.nan, "xti": 0.0, "eg": 1.11, "kf": 0.0, "af": 1.0, "nlev": 2.0,
    "gdsnoi": 1.0,
}
_ALIASES = {"vt0": "vto", "tref": "tnom"}
_EXTRA = ("type", "level", "tnom", "njf", "pjf")
_INSTANCE = ("area", "m", "off", "gmin", "temp", "dtemp")
#: (terminal, internal, row index) of RD and RS
_SERIES = (("d", "d'", RD), ("s", "s'", RS))


def _channel(vgs, vgd, p):
    """Drain current d'->s' (n-channel sense) and its partials ``(i, gm, gds)`` in (vgs, vds)."""
    vds = vgs - vgd
    vto = p[VTO]
    beta = p[BETA]
    lam = p[LAMBDA]
    b = p[B]
    if vds >= 0.0:
        vgst = vgs - vto
        if vgst <= 0.0:
            return 0.0, 0.0, 0.0
        betap = beta * (1.0 + lam * vds)
        bfac = p[BFAC]
        if vgst >= vds:
            apart = 2.0 * b + 3.0 * bfac * (vgst - vds)
            cpart = vds * (vds * (bfac * vds - b) + vgst * apart)
            return (betap * cpart, betap * vds * (apart + 3.0 * bfac * vgst),
                    betap * (vgst - vds) * apart + beta * lam * cpart)
        bfac = vgst * bfac
        cpart = vgst * vgst * (b + bfac)
        return betap * cpart, betap * vgst * (2.0 * b + 3.0 * bfac), lam * beta * cpart
    vgdt = vgd - vto
    if vgdt <= 0.0:
        return 0.0, 0.0, 0.0
    betap = beta * (1.0 - lam * vds)
    bfac = p[BFAC]
    if vgdt + vds >= 0.0:
        apart = 2.0 * b + 3.0 * bfac * (vgdt + vds)
        cpart = vds * (-vds * (-bfac * vds - b) + vgdt * apart)
        gm = betap * vds * (apart + 3.0 * bfac * vgdt)
        return (betap * cpart, gm,
                betap * (vgdt + vds) * apart - beta * lam * cpart - gm)
    bfac = vgdt * bfac
    gm = -betap * vgdt * (2.0 * b + 3.0 * bfac)
    cpart = vgdt * vgdt * (b + bfac)
    return -betap * cpart, gm, lam * beta * cpart - gm


def evaluate(u, p, c, g, q, cq):
    """The contract's ``evaluate`` (docs/devices.md) of one JFET, as ngspice 39 jfetload.c.

    Parameters
    ----------
    u, p
        Controls vgs, vgd (V) and the row of :func:`parameters`.
    c, g, q, cq
        Written: currents, ``dc/du``, charges and ``dq/du`` of :data:`OUTPUTS`.
    """
    for k in range(3):
        c[k] = 0.0
        q[k] = 0.0
        for j in range(2):
            g[k, j] = 0.0
            cq[k, j] = 0.0
    t = p[TYPE]
    vgs = t * u[0]
    vgd = t * u[1]
    vt = p[VT]
    gmin = p[GMIN]
    csat = p[IS]
    for k in range(2):
        v = vgs if k == 0 else vgd
        if v < -3.0 * vt:
            arg = 3.0 * vt / (v * math.e)
            arg = arg * arg * arg
            current = -csat * (1.0 + arg) + gmin * v
            conductance = csat * 3.0 * arg / v + gmin
        else:  # 709: ngspice's MAX_EXP_ARG, so that a limited step cannot overflow
            e = math.exp(min(v / vt, 709.0))
            current = csat * (e - 1.0) + gmin * v
            conductance = csat * e / vt + gmin
        c[k + 1] = t * current
        g[k + 1, k] = conductance
    current, gm, gds = _channel(vgs, vgd, p)
    c[0] = t * current
    g[0, 0] = gm + gds
    g[0, 1] = -gds

    pb = p[PB]
    twop = pb + pb
    fcpb = p[FC] * pb
    fcpb2 = fcpb * fcpb
    for k in range(2):
        v = vgs if k == 0 else vgd
        cz = p[CGS] if k == 0 else p[CGD]
        if cz == 0.0:
            continue
        czf2 = cz / p[F2]
        if v < fcpb:
            sarg = math.sqrt(1.0 - v / pb)
            charge = twop * cz * (1.0 - sarg)
            capacitance = cz / sarg
        else:
            charge = cz * p[F1] + czf2 * (p[F3] * (v - fcpb) + (v * v - fcpb2) / (twop + twop))
            capacitance = czf2 * (p[F3] + v / twop)
        q[k + 1] = t * charge
        cq[k + 1, k] = capacitance

    m = p[M]
    if m != 1.0:
        for k in range(3):
            c[k] *= m
            q[k] *= m
            for j in range(2):
                g[k, j] *= m
                cq[k, j] *= m


def limit(u_new, u_old, p, out):
    """ngspice's pnjlim then fetlim (around VTO) on vgs and vgd; True if pnjlim limited.

    Parameters
    ----------
    u_new, u_old
        Controls of the Newton step and of the previous iterate (V).
    p, out
        Parameter row; the controls to use (written, V).
    """
    t = p[TYPE]
    limited = False
    for j in range(2):
        new = t * u_new[j]
        old = t * u_old[j]
        value, hit = pnjlim(new, old, p[VT], p[VCRIT])
        limited = limited or hit
        value = fetlim(value, old, p[VTO])
        out[j] = t * value
    return limited


def series_resistances(p) -> tuple[tuple[str, str, float], ...]:
    """RD and RS per device (the area-scaled row values divided by m).

    Parameters
    ----------
    p
        Parameter row.

    Examples
    --------
    >>> series_resistances(parameters({"rd": 50.0, "rs": 20.0}, {"area": 2.0, "m": 5.0}, 27.0, 27.0))
    (('d', "d'", 5.0), ('s', "s'", 2.0))
    """
    return series_resistors(p, _SERIES, float(p[M]))


def parameters(model: Mapping[str, object], instance: Mapping[str, object], temperature: float,
               nominal: float, *, physics: Physics = SI_PHYSICS) -> np.ndarray:
    """The parameter row of one JFET at ``temperature`` (degC), model measured at ``nominal``.

    Parameters
    ----------
    model
        Card values by lower-case name (missing ones at :data:`DEFAULTS`), ``type`` +1/-1 or
        ``"njf"``/``"pjf"``; ``tnom`` overrides ``nominal``.
    instance
        ``area``, ``m``, ``gmin`` (default 1e-12 S), ``temp``/``dtemp``.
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
    check_names(card, DEFAULTS, _EXTRA, "JFET", "model")
    check_names(instance, {}, _INSTANCE, "JFET", "instance")
    value = {name: model_value(card, DEFAULTS, name) for name in DEFAULTS}
    t = polarity(card, ("njf",), ("pjf",), "JFET")
    for name in ("beta", "is", "pb"):
        if not value[name] > 0.0:
            raise NetlistError(f"JFET model: {name.upper()} must be positive, got {value[name]:g}")
    for name in ("rd", "rs", "cgs", "cgd", "lambda", "kf"):
        if value[name] < 0.0:
            raise NetlistError(f"JFET model: {name.upper()} must not be negative, "
                               f"got {value[name]:g}")
    area = float(instance.get("area", 1.0))  # type: ignore[arg-type]
    multiplier = float(instance.get("m", 1.0))  # type: ignore[arg-type]
    if not area > 0.0 or not multiplier > 0.0:
        raise NetlistError(f"JFET: area and m must be positive (got area={area:g}, "
                           f"m={multiplier:g})")
    tnom = float(card.get("tnom", nominal)) + 273.15  # type: ignore[arg-type]
    if "temp" in instance:
        kelvin = float(instance["temp"]) + 273.15  # type: ignore[arg-type]
    else:
        kelvin = float(temperature) + float(instance.get("dtemp", 0.0)) + 273.15  # type: ignore[arg-type]
    if not kelvin > 0.0 or not tnom > 0.0:
        raise NetlistError("JFET: temperatures must be above absolute zero")
    fc = min(value["fc"], 0.95)  # jfettemp.c limits FC to 0.95
    vt, _, _ = bandgap_factors(kelvin, physics)
    ratio1 = kelvin / tnom - 1.0
    saturation = value["is"] * math.exp(ratio1 * value["eg"] / vt) * (ratio1 + 1.0) ** value["xti"]
    cgs, pb = junction_temperature(value["cgs"], value["pb"], 0.5, kelvin, tnom, physics)
    cgd, _ = junction_temperature(value["cgd"], value["pb"], 0.5, kelvin, tnom, physics)
    if math.isnan(value["vtotc"]):
        vto = value["vto"] - value["tcv"] * (kelvin - tnom)
    else:
        vto = value["vto"] + value["vtotc"] * (kelvin - tnom)
    if math.isnan(value["betatce"]):
        beta = value["beta"] * (kelvin / tnom) ** value["bex"]
    else:
        beta = value["beta"] * 1.01 ** (value["betatce"] * (kelvin - tnom))
    xfc = math.log(1.0 - fc)

    row = np.zeros(len(PARAMETER_NAMES))
    row[TYPE] = t
    row[M] = multiplier
    row[GMIN] = float(instance.get("gmin", 1e-12))  # type: ignore[arg-type]
    row[TEMP] = kelvin
    row[VT] = vt
    row[VTO] = vto
    row[BETA] = beta * area
    row[LAMBDA] = value["lambda"]
    row[B] = value["b"]
    # ngspice computes (1 - B)/(PB - VTO) with the card's PB and VTO, not their
    # temperature values (jfettemp.c)
    row[BFAC] = (1.0 - value["b"]) / (value["pb"] - value["vto"])
    row[IS] = saturation * area
    row[CGS] = cgs * area
    row[CGD] = cgd * area
    row[PB] = pb
    row[FC] = fc
    row[F1] = pb * (1.0 - math.exp(0.5 * xfc)) / 0.5
    row[F2] = math.exp(1.5 * xfc)
    row[F3] = 1.0 - fc * 1.5
    row[VCRIT] = vt * math.log(vt / (math.sqrt(2.0) * saturation))
    row[RD] = value["rd"] / area
    row[RS] = value["rs"] / area
    row[KF] = value["kf"]
    row[AF] = value["af"]
    row[GDSNOI] = value["gdsnoi"]
    row[NLEV] = value["nlev"]
    return row


def noise(u, p, c, g) -> list:
    """The contract's ``noise`` as ngspice's jfetnoi.c: RD, RS, the channel and flicker.

    Parameters
    ----------
    u, p
        Controls (V) and parameter row at the operating point.
    c, g
        Currents (A) and ``dc/du`` (S) of :func:`evaluate` there.

    Returns
    -------
    list
        ``(terminal pair, kind, psd)`` entries (docs/devices.md, "JFET").
    """
    m = float(p[M])
    four_kt = 4.0 * BOLTZMANN * float(p[TEMP])
    sources = series_noise(p, _SERIES, four_kt, m)
    t = float(p[TYPE])
    if p[NLEV] < 3.0:
        gm = abs(float(g[0, 0] + g[0, 1]))
        channel = four_kt * 2.0 / 3.0 * gm
    else:
        vgs = t * float(u[0])
        vds = vgs - t * float(u[1])
        vgst = vgs - float(p[VTO])
        alpha = 1.0 - vds / vgst if vgst >= vds else 0.0
        beta = float(p[BETA]) * m
        channel = (four_kt * 2.0 / 3.0 * beta * vgst * (1.0 + alpha + alpha * alpha)
                   / (1.0 + alpha) * float(p[GDSNOI]))
    sources.append((("d'", "s'"), "thermal", white(channel)))
    if p[KF] > 0.0:
        drain = abs(float(c[0] - c[2])) / m
        sources.append((("d'", "s'"), "flicker",
                        flicker(m * float(p[KF]) * max(drain, 1e-38) ** float(p[AF]))))
    return sources


def model_parameters(circuit, name: str, *, element: str | None = None, env=None,
                     origin=None) -> dict[str, object]:
    """The ``.model`` card ``name`` (type word ``njf``/``pjf``) as :func:`parameters` reads it.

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
    >>> circuit = Circuit.from_spice("t\\nJ1 d g 0 jmod\\n.model jmod njf vt0=-1.5 beta=2m\\n")
    >>> values = model_parameters(circuit, "jmod")
    >>> values["type"], values["vto"], values["beta"]  # VT0: ngspice's alias of VTO
    (1.0, -1.5, 0.002)
    """
    return read_model_card(circuit, name, DEFAULTS, _ALIASES, {"njf": 1.0, "pjf": -1.0}, "JFET",
                           element=element, env=env or {}, origin=origin)


def small_signal(g, cq, p) -> dict:
    """The AC stamp (:func:`~circuitlab.devices.semiconductor.admittance_values`).

    Parameters
    ----------
    g, cq, p
        ``dc/du`` (S), ``dq/du`` (F) of :func:`evaluate` at the operating point; parameter row.

    Examples
    --------
    >>> row = parameters({"vto": -2.0, "beta": 1e-4}, {}, 27.0, 27.0)
    >>> c, g, q, cq = np.zeros(3), np.zeros((3, 2)), np.zeros(3), np.zeros((3, 2))
    >>> evaluate(np.array([0.0, -5.0]), row, c, g, q, cq)  # vgs = 0, vgd = -5 V: saturation
    >>> round(small_signal(g, cq, row)["G0_1"], 9)  # gm = 2 BETA (vgs - VTO), drain row, gate column
    0.0004
    """
    import sys

    return admittance_values(sys.modules[__name__], g, cq, p)


def initial_controls(p, out) -> bool:
    """ngspice's first iterate (MODEINITJCT): vgs = vgd = -1 V in the n-channel sense; True.

    Parameters
    ----------
    p, out
        Parameter row; the first controls (written, V).

    Examples
    --------
    >>> out = np.zeros(2)
    >>> initial_controls(parameters({"type": "pjf"}, {}, 27.0, 27.0), out), out
    (True, array([1., 1.]))
    """
    out[0] = -p[TYPE]
    out[1] = -p[TYPE]
    return True
