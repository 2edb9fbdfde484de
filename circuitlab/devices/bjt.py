"""Bipolar transistor: the Gummel-Poon model as ngspice 39 computes it (BJT level 1).

Sources: ngspice 39 src/spicelib/devices/bjt/bjtload.c, bjttemp.c, bjtsetup.c, bjtnoise.c;
P. Antognetti, G. Massobrio, *Semiconductor Device Modeling with SPICE*, 2nd ed. 1993, ch. 2.
Equations, what is not modelled (PTF, RCO, IBE/IBC, tlev > 0) and the noise sources:
docs/devices.md, "BJT".  ``b'``, ``c'``, ``e'`` are the internal nodes behind RB, RC, RE.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from circuitlab.constants import BOLTZMANN, ELEMENTARY_CHARGE
from circuitlab.devices.semiconductor import (admittance_values, read_model_card,
                                              NGSPICE_PHYSICS, SI_PHYSICS, Physics,
                                              bandgap_factors, check_names, depletion_charge,
                                              flicker, junction_current, junction_temperature,
                                              model_value, pnjlim, polarity, series_noise,
                                              series_resistors, white)
from circuitlab.errors import NetlistError

__all__ = ["TERMINALS", "INTERNAL", "CONTROLS", "OUTPUTS", "PARAMETER_NAMES", "DEFAULTS",
           "JIT_HELPERS", "evaluate", "limit", "series_resistances", "parameters", "noise",
           "model_parameters", "small_signal", "initial_controls",
           "NGSPICE_PHYSICS"]

#: collector, base, emitter, substrate (a three-node card ties the substrate to ground)
TERMINALS = ("c", "b", "e", "s")
INTERNAL = ("c'", "b'", "e'")
#: vbe, vbc (internal junctions), vbx (external base to internal collector: the 1 - XCJC
#: part of CJC), substrate to c' (vertical) and to b' (lateral), and across RB
CONTROLS = (("b'", "e'"), ("b'", "c'"), ("b", "c'"), ("s", "c'"), ("s", "b'"), ("b", "b'"))
#: transport c'->e', base-emitter b'->e', base-collector b'->c', b->c' (charge only),
#: substrate (vertical s->c', lateral s->b'), and the bias-dependent part of RB (b->b')
OUTPUTS = (("c'", "e'"), ("b'", "e'"), ("b'", "c'"), ("b", "c'"), ("s", "c'"), ("s", "b'"),
           ("b", "b'"))
JIT_HELPERS = ("junction_current", "depletion_charge", "pnjlim")

PARAMETER_NAMES = (
    "type", "ttype", "lateral", "m", "gmin", "temperature", "vt",
    "is_be", "is_bc", "nf", "nr", "bf", "br", "ise", "ne", "isc", "nc",
    "inv_vaf", "inv_var", "inv_ikf", "inv_ikr",
    "rb", "rbm", "irb", "rb_linear", "rc", "re",
    "cje", "vje", "mje", "cjc", "vjc", "mjc", "xcjc", "cjs", "vjs", "mjs",
    "fc", "f1", "f2", "f3", "f5", "f6", "f7",
    "tf", "xtf", "ovtf", "itf", "tr",
    "iss", "ns", "vcrit", "vcrit_sub", "kf", "af",
)
(TYPE, TTYPE, LATERAL, M, GMIN, TEMP, VT,
 IS_BE, IS_BC, NF, NR, BF, BR, ISE, NE, ISC, NC,
 INV_VAF, INV_VAR, INV_IKF, INV_IKR,
 RB, RBM, IRB, RB_LINEAR, RC, RE,
 CJE, VJE, MJE, CJC, VJC, MJC, XCJC, CJS, VJS, MJS,
 FC, F1, F2, F3, F5, F6, F7,
 TF, XTF, OVTF, ITF, TR,
 ISS, NS, VCRIT, VCRIT_SUB, KF, AF) = range(len(PARAMETER_NAMES))

#: ngspice 39 defaults (bjtsetup.c); inf for VAF, VAR, IKF, IKR, VTF means "none" (ngspice
#: writes 0 for that, which is accepted too); RBM = nan means "equal to RB"
DEFAULTS: dict[str, float] = {
    "is": 1e-16, "bf": 100.0, "nf": 1.0, "vaf": math.inf, "ikf": math.inf, "ise": 0.0,
    "ne": 1.5, "br": 1.0, "nr": 1.0, "var": math.inf, "ikr": math.inf, "isc": 0.0, "nc": 2.0,
    "rb": 0.0, "irb": 0.0, "rbm": math.nan, "re": 0.0, "rc": 0.0,
    "cje": 0.0, "vje": 0.75, "mje": 0.33, "tf": 0.0, "xtf": 0.0, "vtf": math.inf, "itf": 0.0,
    "ptf": 0.0, "cjc": 0.0, "vjc": 0.75, "mjc": 0.33, "xcjc": 1.0, "tr": 0.0,
    "cjs": 0.0, "vjs": 0.75, "mjs": 0.0, "iss": 0.0, "ns": 1.0,
    "fc": 0.5, "eg": 1.11, "xti": 3.0, "xtb": 0.0, "kf": 0.0, "af": 1.0,
    "subs": 0.0,
}
_ALIASES = {"va": "vaf", "ik": "ikf", "c2": "ise", "vb": "var", "c4": "isc", "pe": "vje",
            "me": "mje", "pc": "vjc", "mc": "mjc", "ccs": "cjs", "csub": "cjs", "ps": "vjs",
            "ms": "mjs", "xtb": "xtb", "tref": "tnom"}
_EXTRA = ("type", "level", "tnom", "npn", "pnp")
_INSTANCE = ("area", "m", "off", "gmin", "temp", "dtemp")
#: (terminal, internal, row index) of RC, RB (its zero-bias value) and RE
_SERIES = (("c", "c'", RC), ("b", "b'", RB_LINEAR), ("e", "e'", RE))


def _inverse(value: float) -> float:
    return 0.0 if value == 0.0 or math.isinf(value) else 1.0 / value


def evaluate(u, p, c, g, q, cq):
    """The contract's ``evaluate`` (docs/devices.md) of one BJT, as ngspice 39 bjtload.c.

    In the NPN sense (the row's ``type`` flips PNP voltages and currents); the Jacobian is the
    exact one, including the dependence of RB on ``qb`` and the base current that ngspice
    omits (docs/devices.md, "BJT").

    Parameters
    ----------
    u, p
        Controls of :data:`CONTROLS` (V) and the row of :func:`parameters`.
    c, g, q, cq
        Written: currents, ``dc/du``, charges and ``dq/du`` of :data:`OUTPUTS`.
    """
    for k in range(7):
        c[k] = 0.0
        q[k] = 0.0
        for j in range(6):
            g[k, j] = 0.0
            cq[k, j] = 0.0
    t = p[TYPE]
    ts = p[TTYPE]
    vt = p[VT]
    gmin = p[GMIN]
    vbe = t * u[0]
    vbc = t * u[1]
    vbx = t * u[2]
    sub_control = 4 if p[LATERAL] > 0.0 else 3
    sub_index = sub_control + 1
    vsub = ts * u[sub_control]

    vtn = vt * p[NF]
    cbe, gbe = junction_current(vbe, p[IS_BE], vtn)
    cben, gben = 0.0, 0.0
    if p[ISE] != 0.0:
        cben, gben = junction_current(vbe, p[ISE], p[NE] * vt)
    cben += gmin * vbe
    gben += gmin
    cbc, gbc = junction_current(vbc, p[IS_BC], vt * p[NR])
    cbcn, gbcn = 0.0, 0.0
    if p[ISC] != 0.0:
        cbcn, gbcn = junction_current(vbc, p[ISC], p[NC] * vt)
    cbcn += gmin * vbc
    gbcn += gmin
    if p[ISS] != 0.0:
        vts = vt * p[NS]
        if vsub <= -3.0 * vts:
            arg = 3.0 * vts / (vsub * math.e)
            arg = arg * arg * arg
            gdsub = p[ISS] * 3.0 * arg / vsub + gmin
            cdsub = -p[ISS] * (1.0 + arg) + gmin * vsub
        else:
            evsub = math.exp(min(709.0, vsub / vts))
            gdsub = p[ISS] * evsub / vts + gmin
            cdsub = p[ISS] * (evsub - 1.0) + gmin * vsub
    else:
        gdsub = gmin
        cdsub = gmin * vsub

    # base charge qb (Massobrio & Antognetti ch. 2, the Gummel-Poon base charge)
    q1 = 1.0 / (1.0 - p[INV_VAF] * vbc - p[INV_VAR] * vbe)
    if p[INV_IKF] == 0.0 and p[INV_IKR] == 0.0:
        qb = q1
        dqbdve = q1 * qb * p[INV_VAR]
        dqbdvc = q1 * qb * p[INV_VAF]
    else:
        q2 = p[INV_IKF] * cbe + p[INV_IKR] * cbc
        arg = max(0.0, 1.0 + 4.0 * q2)
        sqarg = 1.0
        if arg != 0.0:
            sqarg = math.sqrt(arg)
        qb = q1 * (1.0 + sqarg) / 2.0
        dqbdve = q1 * (qb * p[INV_VAR] + p[INV_IKF] * gbe / sqarg)
        dqbdvc = q1 * (qb * p[INV_VAF] + p[INV_IKR] * gbc / sqarg)

    transport = (cbe - cbc) / qb
    go = (gbc + (cbe - cbc) * dqbdvc / qb) / qb
    gm = (gbe - (cbe - cbc) * dqbdve / qb) / qb - go
    ibe = cbe / p[BF] + cben
    ibc = cbc / p[BR] + cbcn
    gpi = gbe / p[BF] + gben
    gmu = gbc / p[BR] + gbcn

    c[0] = t * transport
    g[0, 0] = gm + go
    g[0, 1] = -go
    c[1] = t * ibe
    g[1, 0] = gpi
    c[2] = t * ibc
    g[2, 1] = gmu
    c[sub_index] = ts * cdsub
    g[sub_index, sub_control] = gdsub

    # base resistance: the row's linear RB is stamped by the host; this output carries
    # (gx - 1/RB) * v(b, b') with gx of ngspice (the IRB law of Massobrio & Antognetti ch. 2)
    if p[RB_LINEAR] > 0.0:
        rbpr = p[RBM]
        rbpi = p[RB] - p[RBM]
        cb = ibe + ibc
        if p[IRB] != 0.0:
            x = cb / p[IRB]
            dx_dcb = 1.0 / p[IRB]
            if x < 1e-9:
                x = 1e-9
                dx_dcb = 0.0
            root = math.sqrt(1.0 + 14.59025 * x)
            sx = math.sqrt(x)
            z = (-1.0 + root) / 2.4317 / sx
            tz = math.tan(z)
            resistance = rbpr + 3.0 * rbpi * (tz - z) / z / tz / tz
            dz_dx = (14.59025 / (2.0 * root) * sx - (root - 1.0) / (2.0 * sx)) / (2.4317 * x)
            sec2 = 1.0 + tz * tz
            num = tz - z
            den = z * tz * tz
            dden = tz * tz + 2.0 * z * tz * sec2
            df_dz = ((sec2 - 1.0) * den - num * dden) / (den * den)
            dr_dcb = 3.0 * rbpi * df_dz * dz_dx * dx_dcb
            dr_dve = dr_dcb * gpi
            dr_dvc = dr_dcb * gmu
        else:
            resistance = rbpr + rbpi / qb
            dr_dve = -rbpi / (qb * qb) * dqbdve
            dr_dvc = -rbpi / (qb * qb) * dqbdvc
        gx = 1.0 / resistance
        vrb = u[5]
        c[6] = (gx - 1.0 / p[RB_LINEAR]) * vrb
        g[6, 5] = gx - 1.0 / p[RB_LINEAR]
        g[6, 0] = -gx * gx * dr_dve * vrb * t
        g[6, 1] = -gx * gx * dr_dvc * vrb * t

    # charges (transit time: Massobrio & Antognetti ch. 2; depletion: ch. 1)
    tf = p[TF]
    qbe_diffusion = tf * cbe
    capbe_diffusion = tf * gbe
    geqcb = 0.0
    if tf != 0.0 and vbe > 0.0:
        argtf = 0.0
        arg2 = 0.0
        arg3 = 0.0
        if p[XTF] != 0.0:
            argtf = p[XTF]
            if p[OVTF] != 0.0:
                argtf = argtf * math.exp(vbc * p[OVTF])
            arg2 = argtf
            if p[ITF] != 0.0:
                temp = cbe / (cbe + p[ITF])
                argtf = argtf * temp * temp
                arg2 = argtf * (3.0 - temp - temp)
            arg3 = cbe * argtf * p[OVTF]
        cbe_mod = cbe * (1.0 + argtf) / qb
        gbe_mod = (gbe * (1.0 + arg2) - cbe_mod * dqbdve) / qb
        geqcb = tf * (arg3 - cbe_mod * dqbdvc) / qb
        qbe_diffusion = tf * cbe_mod
        capbe_diffusion = tf * gbe_mod
    qdep, cdep = depletion_charge(vbe, p[CJE], p[VJE], p[MJE], p[FC], p[F1], p[F2], p[F3])
    q[1] = t * (qbe_diffusion + qdep)
    cq[1, 0] = capbe_diffusion + cdep
    cq[1, 1] = geqcb
    czbc = p[CJC] * p[XCJC]
    qdep, cdep = depletion_charge(vbc, czbc, p[VJC], p[MJC], p[FC], p[F5], p[F6], p[F7])
    q[2] = t * (p[TR] * cbc + qdep)
    cq[2, 1] = p[TR] * gbc + cdep
    qdep, cdep = depletion_charge(vbx, p[CJC] - czbc, p[VJC], p[MJC], p[FC],
                                  p[F5], p[F6], p[F7])
    q[3] = t * qdep
    cq[3, 2] = cdep
    czsub = p[CJS]
    if czsub != 0.0:
        if vsub < 0.0:
            arg = 1.0 - vsub / p[VJS]
            sarg = math.exp(-p[MJS] * math.log(arg))
            q[sub_index] = ts * p[VJS] * czsub * (1.0 - arg * sarg) / (1.0 - p[MJS])
            cq[sub_index, sub_control] = czsub * sarg
        else:
            q[sub_index] = ts * vsub * czsub * (1.0 + p[MJS] * vsub / (2.0 * p[VJS]))
            cq[sub_index, sub_control] = czsub * (1.0 + p[MJS] * vsub / p[VJS])

    m = p[M]
    if m != 1.0:
        for k in range(7):
            c[k] *= m
            q[k] *= m
            for j in range(6):
                g[k, j] *= m
                cq[k, j] *= m


def limit(u_new, u_old, p, out):
    """ngspice's pnjlim on vbe, vbc (vt, vcrit of IS) and the substrate junction; True if limited.

    The other controls are copied: vbx and v(b, b') follow from the node voltages.

    Parameters
    ----------
    u_new, u_old
        Controls of the Newton step and of the previous iterate (V).
    p, out
        Parameter row; the controls to use (written, V).
    """
    for j in range(6):
        out[j] = u_new[j]
    t = p[TYPE]
    ts = p[TTYPE]
    value, limited_be = pnjlim(t * u_new[0], t * u_old[0], p[VT], p[VCRIT])
    out[0] = t * value
    value, limited_bc = pnjlim(t * u_new[1], t * u_old[1], p[VT], p[VCRIT])
    out[1] = t * value
    sub_index = 4 if p[LATERAL] > 0.0 else 3
    value, limited_sub = pnjlim(ts * u_new[sub_index], ts * u_old[sub_index], p[VT],
                                p[VCRIT_SUB])
    out[sub_index] = ts * value
    return limited_be or limited_bc or limited_sub


def series_resistances(p) -> tuple[tuple[str, str, float], ...]:
    """RC, RB (its zero-bias value; the bias-dependent rest is output 6) and RE, per device.

    Parameters
    ----------
    p
        Parameter row.

    Examples
    --------
    >>> series_resistances(parameters({"rc": 10.0, "rb": 100.0}, {"m": 2.0}, 27.0, 27.0))
    (('c', "c'", 5.0), ('b', "b'", 50.0), ('e', "e'", 0.0))
    """
    return series_resistors(p, _SERIES, float(p[M]))


def _kelvin(celsius: float, what: str) -> float:
    kelvin = float(celsius) + 273.15
    if not kelvin > 0.0:
        raise NetlistError(f"bipolar transistor: {what} {celsius} degC is below absolute zero")
    return kelvin


def _card(model: Mapping[str, object]) -> dict[str, object]:
    card: dict[str, object] = {}
    for name, value in model.items():
        key = _ALIASES.get(name.lower(), name.lower())
        card[key] = value
    return card


def parameters(model: Mapping[str, object], instance: Mapping[str, object], temperature: float,
               nominal: float, *, physics: Physics = SI_PHYSICS) -> np.ndarray:
    """The parameter row of one BJT at ``temperature`` (degC), model measured at ``nominal``.

    Parameters
    ----------
    model
        Card values by lower-case name (ngspice aliases such as ``va``, ``c2`` accepted; missing
        ones at :data:`DEFAULTS`); ``type`` +1/-1 or ``"npn"``/``"pnp"``; ``tnom`` overrides
        ``nominal``.
    instance
        ``area``, ``m``, ``gmin`` (default 1e-12 S), ``temp``/``dtemp`` (degC).
    temperature, nominal
        Circuit and nominal temperatures (degC).
    physics
        Constants k, q (docs/devices.md, "The contract").

    Returns
    -------
    numpy.ndarray
        The row of :data:`PARAMETER_NAMES`.

    Raises
    ------
    NetlistError
        For an unsupported or invalid parameter (one line).
    """
    card = _card(model)
    check_names(card, DEFAULTS, _EXTRA, "bipolar transistor", "model")
    check_names(instance, {}, _INSTANCE, "bipolar transistor", "instance")
    value = {name: model_value(card, DEFAULTS, name) for name in DEFAULTS}
    t = polarity(card, ("npn",), ("pnp",), "bipolar transistor")
    if value["ptf"] != 0.0:
        raise NetlistError("bipolar transistor model: excess phase PTF is not modelled (set PTF=0)")
    for name in ("is", "bf", "br", "nf", "nr", "ne", "nc", "ns", "vje", "vjc", "vjs"):
        if not value[name] > 0.0:
            raise NetlistError(f"bipolar transistor model: {name.upper()} must be positive, "
                               f"got {value[name]:g}")
    for name in ("rb", "re", "rc", "cje", "cjc", "cjs", "tf", "tr", "ise", "isc", "iss", "irb",
                 "itf", "kf"):
        if value[name] < 0.0:
            raise NetlistError(f"bipolar transistor model: {name.upper()} must not be negative, "
                               f"got {value[name]:g}")
    if not 0.0 <= value["xcjc"] <= 1.0:
        raise NetlistError(f"bipolar transistor model: XCJC must lie in [0, 1], "
                           f"got {value['xcjc']:g}")
    area = float(instance.get("area", 1.0))  # type: ignore[arg-type]
    multiplier = float(instance.get("m", 1.0))  # type: ignore[arg-type]
    if not area > 0.0 or not multiplier > 0.0:
        raise NetlistError(f"bipolar transistor: area and m must be positive "
                           f"(got area={area:g}, m={multiplier:g})")
    gmin = float(instance.get("gmin", 1e-12))  # type: ignore[arg-type]
    tnom = _kelvin(float(card.get("tnom", nominal)), "TNOM")  # type: ignore[arg-type]
    if "temp" in instance:
        kelvin = _kelvin(float(instance["temp"]), "temperature")  # type: ignore[arg-type]
    else:
        kelvin = _kelvin(float(temperature) + float(instance.get("dtemp", 0.0)),  # type: ignore[arg-type]
                         "temperature")
    subs = value["subs"]
    if subs == 0.0:
        subs = 1.0 if t > 0 else -1.0  # ngspice: vertical NPN, lateral PNP
    if subs not in (1.0, -1.0):
        raise NetlistError(f"bipolar transistor model: SUBS must be 1 (vertical) or -1 (lateral), "
                           f"got {subs:g}")

    row = np.zeros(len(PARAMETER_NAMES))
    row[TYPE] = t
    row[TTYPE] = t * subs
    row[LATERAL] = 1.0 if subs < 0 else 0.0
    row[M] = multiplier
    row[GMIN] = gmin
    row[TEMP] = kelvin
    vt, _, _ = bandgap_factors(kelvin, physics)
    row[VT] = vt
    mje = min(value["mje"], 0.999)
    mjc = min(value["mjc"], 0.999)
    mjs = min(value["mjs"], 0.999)
    fc = min(value["fc"], 0.9999)  # bjttemp.c limits FC to 0.9999

    # saturation currents and betas (bjttemp.c, tlev = 0; Massobrio & Antognetti ch. 2)
    ratlog = math.log(kelvin / tnom)
    ratio1 = kelvin / tnom - 1.0
    factlog = ratio1 * value["eg"] / vt + value["xti"] * ratlog
    factor = math.exp(factlog)
    bfactor = math.exp(ratlog * value["xtb"])
    saturation = area * value["is"] * factor
    row[IS_BE] = saturation
    # ngspice 39 multiplies the already area-scaled IS once more by AREAB (= AREA) for the
    # base-collector diode (bjttemp.c); reproduced so that area != 1 agrees with it
    row[IS_BC] = saturation * area
    ise = value["ise"]
    if ise > 1e-4:  # ngspice reads a large ISE as a multiple of IS (bjtsetup.c)
        ise = value["is"] * ise
    isc = value["isc"]
    if isc > 1e-4:
        isc = value["is"] * isc
    row[ISE] = area * ise * math.exp(factlog / value["ne"]) / bfactor
    row[ISC] = area * isc * math.exp(factlog / value["nc"]) / bfactor
    row[NE] = value["ne"]
    row[NC] = value["nc"]
    row[NF] = value["nf"]
    row[NR] = value["nr"]
    row[BF] = value["bf"] * bfactor
    row[BR] = value["br"] * bfactor
    row[INV_VAF] = _inverse(value["vaf"])
    row[INV_VAR] = _inverse(value["var"])
    row[INV_IKF] = _inverse(value["ikf"]) / area
    row[INV_IKR] = _inverse(value["ikr"]) / area
    rbm = value["rb"] if math.isnan(value["rbm"]) else value["rbm"]
    row[RB] = value["rb"] / area
    row[RBM] = rbm / area
    row[IRB] = value["irb"] * area
    row[RB_LINEAR] = value["rb"] / area
    row[RC] = value["rc"] / area
    row[RE] = value["re"] / area
    if value["rb"] > 0.0 and rbm <= 0.0:
        raise NetlistError(f"bipolar transistor model: RBM must be positive when RB is, "
                           f"got {rbm:g}")

    # junction capacitances (tlevc = 0)
    cje, vje = junction_temperature(value["cje"], value["vje"], mje, kelvin, tnom, physics)
    cjc, vjc = junction_temperature(value["cjc"], value["vjc"], mjc, kelvin, tnom, physics)
    cjs, vjs = junction_temperature(value["cjs"], value["vjs"], mjs, kelvin, tnom, physics)
    row[CJE], row[VJE], row[MJE] = cje * area, vje, mje
    row[CJC], row[VJC], row[MJC] = cjc * area, vjc, mjc
    row[XCJC] = value["xcjc"]
    row[CJS], row[VJS], row[MJS] = cjs * area, vjs, mjs
    xfc = math.log(1.0 - fc)
    row[FC] = fc
    row[F1] = vje * (1.0 - math.exp((1.0 - mje) * xfc)) / (1.0 - mje)
    row[F2] = math.exp((1.0 + mje) * xfc)
    row[F3] = 1.0 - fc * (1.0 + mje)
    row[F5] = vjc * (1.0 - math.exp((1.0 - mjc) * xfc)) / (1.0 - mjc)
    row[F6] = math.exp((1.0 + mjc) * xfc)
    row[F7] = 1.0 - fc * (1.0 + mjc)
    row[TF] = value["tf"]
    row[XTF] = value["xtf"]
    row[OVTF] = _inverse(value["vtf"]) / 1.44
    row[ITF] = value["itf"] * area
    row[TR] = value["tr"]
    row[ISS] = area * value["iss"] * factor
    row[NS] = value["ns"]
    row[VCRIT] = vt * math.log(vt / (math.sqrt(2.0) * saturation))
    row[VCRIT_SUB] = (vt * math.log(vt / (math.sqrt(2.0) * row[ISS])) if row[ISS] > 0.0
                      else 50.0)
    row[KF] = value["kf"]
    row[AF] = value["af"]
    return row


def noise(u, p, c, g) -> list:
    """The contract's ``noise`` as ngspice's bjtnoise.c: RB (``4kT gx``), RC, RE, shot, flicker.

    Parameters
    ----------
    u, p
        Controls (V) and parameter row (its temperature the device's) at the operating point.
    c, g
        Currents (A) and ``dc/du`` (S) of :func:`evaluate` there.

    Returns
    -------
    list
        ``(terminal pair, kind, psd)`` entries (docs/devices.md, "BJT").
    """
    m = float(p[M])
    four_kt = 4.0 * BOLTZMANN * float(p[TEMP])
    collector = abs(float(c[0] - c[2]))
    base = abs(float(c[1] + c[2]))
    sources: list = []
    if p[RB_LINEAR] > 0.0:  # bjtnoise.c: 4kT gx, the bias-dependent conductance, not 4kT/RB
        gx = m / float(p[RB_LINEAR]) + float(g[6, 5])
        sources.append((("b", "b'"), "thermal", white(four_kt * gx)))
    sources += series_noise(p, (_SERIES[0], _SERIES[2]), four_kt, m)
    sources.append((("c'", "e'"), "shot", white(2.0 * ELEMENTARY_CHARGE * collector)))
    sources.append((("b'", "e'"), "shot", white(2.0 * ELEMENTARY_CHARGE * base)))
    if p[KF] > 0.0:
        sources.append((("b'", "e'"), "flicker",
                        flicker(m * float(p[KF]) * max(base / m, 1e-38) ** float(p[AF]))))
    return sources


def model_parameters(circuit, name: str, *, element: str | None = None, env=None,
                     origin=None) -> dict[str, object]:
    """The ``.model`` card ``name`` (type word ``npn``/``pnp``) as :func:`parameters` reads it.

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
    >>> circuit = Circuit.from_spice("t\\nQ1 c b 0 q2n\\n.model q2n pnp bf=200 va=50\\n")
    >>> values = model_parameters(circuit, "q2n")
    >>> values["type"], values["bf"], values["vaf"]  # VA: ngspice's alias of VAF
    (-1.0, 200.0, 50.0)
    """
    return read_model_card(circuit, name, DEFAULTS, _ALIASES, {"npn": 1.0, "pnp": -1.0}, "bipolar transistor",
                           element=element, env=env or {}, origin=origin)


def small_signal(g, cq, p) -> dict:
    """The AC stamp (:func:`~circuitlab.devices.semiconductor.admittance_values`), RB as bjtacld.c's ``gx`` alone.

    Parameters
    ----------
    g, cq, p
        ``dc/du`` (S), ``dq/du`` (F) of :func:`evaluate` at the operating point; parameter row.
    """
    import sys

    # bjtacld.c stamps gx alone: a CE stage's mid-band gain then agrees with ngspice to
    # 4e-4 dB, 0.017 dB with these terms kept
    g = np.array(g, dtype=float)
    g[6, 0] = 0.0
    g[6, 1] = 0.0
    return admittance_values(sys.modules[__name__], g, cq, p)


def initial_controls(p, out) -> bool:
    """ngspice's first iterate (MODEINITJCT): vbe at vcrit, the other controls at 0; True.

    Parameters
    ----------
    p, out
        Parameter row; the first controls (written, V).

    Examples
    --------
    >>> out, vt = np.zeros(6), BOLTZMANN * 300.15 / ELEMENTARY_CHARGE
    >>> initial_controls(parameters({"is": 1e-16}, {}, 27.0, 27.0), out), out[1:].tolist()
    (True, [0.0, 0.0, 0.0, 0.0, 0.0])
    >>> math.isclose(out[0], vt * math.log(vt / (math.sqrt(2) * 1e-16)))  # vcrit = vt ln(vt / (sqrt 2 IS))
    True
    """
    for j in range(6):
        out[j] = 0.0
    out[0] = p[TYPE] * p[VCRIT]
    return True
