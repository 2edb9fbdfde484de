"""Pieces shared by the device modules: junctions, depletion charge, limiting, card reading.

The scalar functions are plain Python that numba compiles (math module only); the
Python-only helpers compute ngspice 39's ``*temp.c`` temperature factors, read model cards,
list series resistances and their noise and fold the small-signal stamp (docs/devices.md,
"Shared pieces").  References: ngspice 39 src/spicelib/devices/devsup.c (DEVpnjlim,
DEVfetlim, DEVlimvds, DEVqmeyer) and bjt/bjttemp.c; P. Antognetti, G. Massobrio,
*Semiconductor Device Modeling with SPICE*, 2nd ed., McGraw-Hill 1993, ch. 1-4.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from circuitlab.constants import (BOLTZMANN, CELSIUS_TO_KELVIN, ELEMENTARY_CHARGE,
                                  NGSPICE_BOLTZMANN, NGSPICE_ELEMENTARY_CHARGE)
from circuitlab.errors import NetlistError

__all__ = ["junction_current", "depletion_charge", "pnjlim", "fetlim", "limvds", "meyer",
           "JIT_HELPERS", "REFERENCE_TEMPERATURE", "Physics", "SI_PHYSICS", "NGSPICE_PHYSICS",
           "bandgap_factors", "model_value", "check_names", "polarity", "series_resistors",
           "series_noise", "white", "flicker"]

#: 27 degC in kelvin, ngspice's REFTEMP (the reference of the bandgap and junction laws)
REFTEMP = 27.0 + CELSIUS_TO_KELVIN
REFERENCE_TEMPERATURE = REFTEMP

#: names of the compiled helpers, in call order (a host compiles them before the device
#: functions that call them, as circuitlab.analysis.tran_kernel does)
JIT_HELPERS = ("junction_current", "depletion_charge", "pnjlim", "fetlim", "limvds", "meyer")


def junction_current(v: float, saturation: float, vte: float):
    """SPICE junction current and conductance ``(i, g)`` without gmin.

    ``IS (exp(v/vte) - 1)`` for ``v >= -3 vte``, then ``-IS (1 + (3 vte/(e v))^3)``
    (ngspice bjtload.c, jfetload.c; Massobrio & Antognetti ch. 1, the junction law, and
    its reverse extension).  The exponent is capped at 709 (ngspice's MAX_EXP_ARG) so a limited
    Newton step never overflows.

    Parameters
    ----------
    v
        Junction voltage (V).
    saturation
        Saturation current (A).
    vte
        Emission voltage ``N kT/q`` (V).

    Returns
    -------
    (i, g)
        Current (A) and conductance (S).

    Examples
    --------
    >>> i, g = junction_current(0.6, 1e-14, 0.025)
    >>> math.isclose(i, 1e-14 * math.expm1(24.0)), math.isclose(g, 1e-14 * math.exp(24.0) / 0.025)
    (True, True)
    """
    if v >= -3.0 * vte:
        e = math.exp(min(v / vte, 709.0))
        return saturation * (e - 1.0), saturation * e / vte
    arg = 3.0 * vte / (v * math.e)
    arg = arg * arg * arg
    return -saturation * (1.0 + arg), saturation * 3.0 * arg / v


def depletion_charge(v: float, cj0: float, pb: float, mj: float, fc: float,
                     f1: float, f2: float, f3: float):
    """Depletion charge and capacitance ``(q, c)`` of a junction (ngspice bjtload.c).

    ``CJ0 PB (1 - (1 - v/PB)^(1-M)) / (1 - M)`` below ``FC PB``, above it the linear
    capacitance extension with ``f1 = PB (1 - (1-FC)^(1-M))/(1-M)``,
    ``f2 = (1-FC)^(1+M)``, ``f3 = 1 - FC (1+M)`` (Massobrio & Antognetti ch. 1, depletion capacitance).

    Parameters
    ----------
    v
        Junction voltage (V).
    cj0, pb, mj
        Zero-bias capacitance (F), junction potential (V), grading coefficient.
    fc
        Forward-bias coefficient FC.
    f1, f2, f3
        The constants above, at the same temperature as ``pb`` and ``mj``.

    Returns
    -------
    (q, c)
        Charge (C) and capacitance (F).

    Examples
    --------
    >>> depletion_charge(-3.0, 4e-12, 1.0, 0.5, 0.5, 0.0, 1.0, 1.0)
    (-8e-12, 2e-12)
    """
    if cj0 == 0.0:
        return 0.0, 0.0
    fcpb = fc * pb
    if v < fcpb:
        arg = 1.0 - v / pb
        sarg = math.exp(-mj * math.log(arg))
        return pb * cj0 * (1.0 - arg * sarg) / (1.0 - mj), cj0 * sarg
    cf2 = cj0 / f2
    return (cj0 * f1 + cf2 * (f3 * (v - fcpb) + (mj / (pb + pb)) * (v * v - fcpb * fcpb)),
            cf2 * (f3 + mj * v / pb))


def pnjlim(new: float, old: float, vt: float, vcrit: float):
    """ngspice 39 DEVpnjlim: ``(value, limited)``, the junction voltage to use for a Newton step.

    Above ``vcrit`` a step over ``2 vt`` becomes ``old + vt (2 + ln((new - old)/vt - 2))``; a
    negative ``new`` is kept above ``-old - 1`` (``old > 0``) or ``2 old - 1``.

    Parameters
    ----------
    new, old
        Proposed and previous junction voltages (V).
    vt, vcrit
        Thermal voltage and critical voltage ``vt ln(vt / (sqrt(2) IS))`` (V).
    """
    if new > vcrit and abs(new - old) > vt + vt:
        if old > 0.0:
            arg = (new - old) / vt
            if arg > 0.0:
                return old + vt * (2.0 + math.log(arg - 2.0)), True
            return old - vt * (2.0 + math.log(2.0 - arg)), True
        return vt * math.log(new / vt), True
    if new < 0.0:
        arg = -old - 1.0 if old > 0.0 else 2.0 * old - 1.0
        if new < arg:
            return arg, True
    return new, False


def fetlim(new: float, old: float, vto: float) -> float:
    """ngspice 39 DEVfetlim: limit the change of a FET gate voltage around threshold ``vto``.

    Parameters
    ----------
    new, old
        Proposed and previous gate voltages (V).
    vto
        Threshold voltage (V).

    Returns
    -------
    float
        The gate voltage to use (V).
    """
    vtsthi = abs(2.0 * (old - vto)) + 2.0
    vtstlo = abs(old - vto) + 1.0
    vtox = vto + 3.5
    delv = new - old
    if old >= vto:
        if old >= vtox:
            if delv <= 0.0:
                if new >= vtox:
                    if -delv > vtstlo:
                        new = old - vtstlo
                else:
                    new = max(new, vto + 2.0)
            elif delv >= vtsthi:
                new = old + vtsthi
        elif delv <= 0.0:
            new = max(new, vto - 0.5)
        else:
            new = min(new, vto + 4.0)
    elif delv <= 0.0:
        if -delv > vtsthi:
            new = old - vtsthi
    else:
        vtemp = vto + 0.5
        if new <= vtemp:
            if delv > vtstlo:
                new = old + vtstlo
        else:
            new = vtemp
    return new


def limvds(new: float, old: float) -> float:
    """ngspice 39 DEVlimvds: the drain-source voltage (V) to use for a Newton step.

    Parameters
    ----------
    new, old
        Proposed and previous drain-source voltages (V).
    """
    if old >= 3.5:
        if new > old:
            return min(new, 3.0 * old + 2.0)
        if new < 3.5:
            return max(new, 2.0)
        return new
    if new > old:
        return min(new, 4.0)
    return max(new, -0.5)


def meyer(vgs: float, vgd: float, von: float, vdsat: float, phi: float, cox: float):
    """Meyer's gate capacitances ``(cgs, cgd, cgb)`` without overlap (ngspice DEVqmeyer, doubled).

    ngspice stores half of each capacitance and adds the half of the previous time
    point; at an operating point it reports twice the stored half, which this returns
    (Massobrio & Antognetti ch. 4, Meyer's model, with ngspice's 25 mV floor on vdsat).

    Parameters
    ----------
    vgs, vgd
        Gate-source and gate-drain voltages (V, n-channel sense, the device's own orientation).
    von, vdsat
        Threshold and saturation voltages (V).
    phi
        Surface potential (V).
    cox
        Oxide capacitance ``Cox' W Leff m`` (F).

    Returns
    -------
    (cgs, cgd, cgb)
        The capacitances (F).
    """
    vgst = vgs - von
    vdsat = max(vdsat, 0.025)
    if vgst <= -phi:
        return 0.0, 0.0, cox
    if vgst <= -phi / 2.0:
        return 0.0, 0.0, -vgst * cox / phi
    if vgst <= 0.0:
        cgb = -vgst * cox / phi
        cgs = 2.0 * (vgst * cox / (1.5 * phi) + cox / 3.0)
        vds = vgs - vgd
        if vds >= vdsat:
            return cgs, 0.0, cgb
        vddif = 2.0 * vdsat - vds
        vddif1 = vdsat - vds
        vddif2 = vddif * vddif
        return cgs * (1.0 - vddif1 * vddif1 / vddif2), cgs * (1.0 - vdsat * vdsat / vddif2), cgb
    vds = vgs - vgd
    if vdsat <= vds:
        return 2.0 * cox / 3.0, 0.0, 0.0
    vddif = 2.0 * vdsat - vds
    vddif1 = vdsat - vds
    vddif2 = vddif * vddif
    return (2.0 * cox * (1.0 - vddif1 * vddif1 / vddif2) / 3.0,
            2.0 * cox * (1.0 - vdsat * vdsat / vddif2) / 3.0, 0.0)


class Physics:
    """The Boltzmann constant and elementary charge a parameter row is computed with.

    Parameters
    ----------
    boltzmann
        k (J/K).
    charge
        q (C).

    :data:`SI_PHYSICS` (the exact 2019 SI values, the default) or
    :data:`NGSPICE_PHYSICS` (CODATA 2014, what ngspice 39 uses: only for bit-level
    comparisons).
    """

    def __init__(self, boltzmann: float, charge: float) -> None:
        self.boltzmann = boltzmann
        self.charge = charge
        self.k_over_q = boltzmann / charge


SI_PHYSICS = Physics(BOLTZMANN, ELEMENTARY_CHARGE)
NGSPICE_PHYSICS = Physics(NGSPICE_BOLTZMANN, NGSPICE_ELEMENTARY_CHARGE)


def bandgap_factors(kelvin: float, physics: Physics):
    """``(vt, egfet, pbfact)`` at ``kelvin``: ngspice's silicon bandgap and junction-potential shift.

    ``egfet = 1.16 - 7.02e-4 T^2 / (T + 1108)`` (eV) and
    ``pbfact = -2 vt (1.5 ln(T/300.15) + q (-egfet/(2kT) + 1.1150877/(2k 300.15)))``
    (ngspice bjttemp.c, jfettemp.c, mos1temp.c; Massobrio & Antognetti ch. 1, temperature dependence).

    Parameters
    ----------
    kelvin, physics
        Temperature (K) and the constants k, q.

    Examples
    --------
    >>> vt, egfet, pbfact = bandgap_factors(REFTEMP, SI_PHYSICS)
    >>> round(vt, 6), round(egfet, 4), abs(pbfact) < 1e-6  # no shift at 300.15 K
    (0.025865, 1.1151, True)
    """
    k = physics.boltzmann
    vt = kelvin * physics.k_over_q
    egfet = 1.16 - (7.02e-4 * kelvin * kelvin) / (kelvin + 1108.0)
    arg = -egfet / (2.0 * k * kelvin) + 1.1150877 / (k * (REFTEMP + REFTEMP))
    pbfact = -2.0 * vt * (1.5 * math.log(kelvin / REFTEMP) + physics.charge * arg)
    return vt, egfet, pbfact


def junction_temperature(cj0: float, pb: float, mj: float, kelvin: float, nominal_kelvin: float,
                         physics: Physics):
    """``(cj0(T), pb(T))``: ngspice's temperature law of a depletion capacitance (tlevc = 0).

    Parameters
    ----------
    cj0, pb, mj
        Capacitance (F), potential (V) and grading coefficient at the nominal temperature.
    kelvin, nominal_kelvin
        Device and nominal temperatures (K).
    physics
        Constants k, q.
    """
    _, _, pbfact = bandgap_factors(kelvin, physics)
    _, _, pbfact1 = bandgap_factors(nominal_kelvin, physics)
    fact1 = nominal_kelvin / REFTEMP
    fact2 = kelvin / REFTEMP
    pbo = (pb - pbfact1) / fact1
    gmaold = (pb - pbo) / pbo
    cj = cj0 / (1.0 + mj * (4e-4 * (nominal_kelvin - REFTEMP) - gmaold))
    pb_t = fact2 * pbo + pbfact
    gmanew = (pb_t - pbo) / pbo
    cj *= 1.0 + mj * (4e-4 * (kelvin - REFTEMP) - gmanew)
    return cj, pb_t


def polarity(model: Mapping[str, object], positive: tuple[str, ...], negative: tuple[str, ...],
             device: str) -> float:
    """+1 or -1 from a model card's ``type`` entry (a number, or a name such as ``npn``/``pnp``).

    Parameters
    ----------
    model
        Card values.
    positive, negative
        Type names of the two polarities (``("npn",)``, ``("pnp",)``).
    device
        Device name for the message.
    """
    kind = model.get("type", 1.0)
    if isinstance(kind, str):
        name = kind.lower()
        if name in positive:
            return 1.0
        if name in negative:
            return -1.0
        raise NetlistError(f"{device} model: type {kind!r} is not one of "
                           f"{', '.join(positive + negative)}")
    value = float(kind)  # type: ignore[arg-type]
    if value not in (1.0, -1.0):
        raise NetlistError(f"{device} model: type must be +1 ({positive[0]}) or -1 "
                           f"({negative[0]}), got {value:g}")
    return value


def check_names(given: Mapping[str, object], known: Mapping[str, float], extra: tuple[str, ...],
                device: str, what: str) -> None:
    """Refuse (one line) a card entry this device does not model.

    Parameters
    ----------
    given
        Card or instance values.
    known, extra
        The modelled names (the device's ``DEFAULTS``) and further accepted names.
    device, what
        Words of the message.

    Examples
    --------
    >>> check_names({"bogus": 1.0}, {"is": 1e-14}, ("type",), "JFET", "model")
    Traceback (most recent call last):
    ...
    circuitlab.errors.NetlistError: JFET model: parameter 'bogus' is not supported (known: is)
    """
    for name in given:
        if name not in known and name not in extra:
            raise NetlistError(f"{device} {what}: parameter {name!r} is not supported "
                               f"(known: {', '.join(sorted(known))})")


def model_value(model: Mapping[str, object], defaults: Mapping[str, float], name: str) -> float:
    """The float value of ``name`` on the card, or its ngspice default (one-line errors otherwise).

    Parameters
    ----------
    model, defaults
        Card values and the device's defaults.
    name
        Parameter name.
    """
    if name not in model:
        return float(defaults[name])
    value = model[name]
    try:
        result = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise NetlistError(f"model parameter {name} = {value!r} is not a number") from None
    if math.isnan(result) and not math.isnan(defaults[name]):
        raise NetlistError(f"model parameter {name} is NaN")
    return result


def series_resistors(p, table, multiplier: float = 1.0) -> tuple[tuple[str, str, float], ...]:
    """The contract's ``series_resistances`` of a row holding them at the indices of ``table``.

    Parameters
    ----------
    p
        Parameter row.
    table
        ``(terminal, internal, row index)`` per series resistance.
    multiplier
        The device multiplier m the row values are divided by (1: already per device).

    Returns
    -------
    tuple
        ``(terminal, internal, resistance)`` (ohm; 0 merges the internal node).

    Examples
    --------
    >>> series_resistors([10.0, 4.0, 2.0], (("d", "d'", 0), ("s", "s'", 2)), multiplier=4.0)
    (('d', "d'", 2.5), ('s', "s'", 0.5))
    """
    return tuple((terminal, internal, float(p[index]) / multiplier)
                 for terminal, internal, index in table)


def white(level: float):
    """The psd ``f -> level`` of a white noise source (shaped like ``f``).

    Parameters
    ----------
    level
        Density (A^2/Hz).

    Returns
    -------
    callable

    Examples
    --------
    >>> white(2.0)(10.0)
    2.0
    """
    return lambda f: level + 0.0 * f


def flicker(level: float):
    """The psd ``f -> level / f`` of a flicker noise source.

    Parameters
    ----------
    level
        Density at 1 Hz (A^2/Hz).

    Returns
    -------
    callable

    Examples
    --------
    >>> flicker(2.0)(10.0)
    0.2
    """
    return lambda f: level / f


def series_noise(p, table, four_kt: float, multiplier: float = 1.0, kind: str = "thermal") -> list:
    """The thermal noise ``4kT m / R`` of each series resistance ``R > 0`` of the row.

    The contract's ``noise`` entries ``((terminal, internal), kind, psd)``, as ngspice's
    bjtnoise.c, jfetnoi.c, mos1noi.c and dionoise.c add them for RB/RC/RE, RD/RS and RS.

    Parameters
    ----------
    p
        Parameter row.
    table
        ``(terminal, internal, row index)`` per series resistance (as :func:`series_resistors`).
    four_kt
        ``4 k T`` at the device temperature (J).
    multiplier
        The device multiplier m the row values are divided by (1: already per device).
    kind
        The sources' label.

    Returns
    -------
    list

    Examples
    --------
    >>> [(pair, kind, psd(1.0)) for pair, kind, psd in series_noise([8.0, 0.0], (("d", "d'", 0), ("s", "s'", 1)), 4.0)]
    [(('d', "d'"), 'thermal', 0.5)]
    """
    return [((terminal, internal), kind, white(four_kt * multiplier / float(p[index])))
            for terminal, internal, index in table if p[index] > 0.0]


def read_model_card(circuit, name: str, defaults: Mapping[str, float], aliases: Mapping[str, str],
                    types: Mapping[str, float], device: str, *, element: str | None, env,
                    origin) -> dict[str, object]:
    """A transistor's ``.model`` card as ``parameters`` reads it: lower-case names, aliases
    resolved, ``type`` from the card's type word (``npn``, ``pjf``, ``nmos`` ...).

    Parameters
    ----------
    circuit
        The circuit holding the cards.
    name
        Model name.
    defaults, aliases
        The device's defaults and ngspice's alternative names.
    types
        Type word -> polarity (``{"npn": 1.0, "pnp": -1.0}``).
    device
        Device name for messages.
    element, env, origin
        Element path, ``.param`` values, element location.

    Returns
    -------
    dict

    Raises
    ------
    NetlistError
        For an unknown model, a type word of another device, or an unsupported parameter.
    """
    card = circuit.model(name) if name else None
    if card is None:
        where = {"source": origin.source, "line": origin.line} if origin is not None else {}
        raise NetlistError(f"unknown model {name!r} (define it with .model)", element=element,
                           **where)
    location = {"source": card.origin.source, "line": card.origin.line} if card.origin else {}
    kind = card.type.lower()
    if kind not in types:
        raise NetlistError(f"model {card.name} is a {card.type!r} model, not one of "
                           f"{', '.join(types)} ({device})", element=f".model {card.name}",
                           **location)
    values: dict[str, object] = {"type": types[kind]}
    try:
        for key, expression in card.parameters:
            lower = key.lower()
            values[aliases.get(lower, lower)] = float(expression.evaluate(env))
    except NetlistError as error:
        raise error.located(element=f".model {card.name}", **location) from None
    unknown = sorted(set(values) - set(defaults) - {"type", "level", "tnom"})
    if unknown:
        raise NetlistError(f"model {card.name}: unsupported {device} parameters "
                           f"{', '.join(unknown)}", element=f".model {card.name}", **location)
    level = values.pop("level", 1.0)
    if level != 1.0:
        raise NetlistError(f"model {card.name}: only {device} level 1 is modelled "
                           f"(got level={level:g})", element=f".model {card.name}", **location)
    return values


def terminal_admittance(module, g, cq, p, keep_internal=False):
    """The device's small-signal admittance between its terminals: ``(G, C)`` (n x n each).

    The Jacobian blocks ``g = dc/du``, ``cq = dq/du`` are placed between the terminals and
    internal nodes of ``module`` (``CONTROLS``, ``OUTPUTS``), the ``series_resistances``
    added, and the internal nodes eliminated (Schur complement): ``G`` exactly, ``C`` to
    first order in ``s`` (exact while ``omega C R`` of a series resistance stays small,
    the GHz range for RB, RC, RE of a small transistor).

    Parameters
    ----------
    module
        The device module.
    g, cq
        Jacobian blocks at the operating point.
    p
        Parameter row.

    keep_internal
        True: keep the internal nodes behind nonzero series resistances as unknowns (no
        elimination, exact at every frequency) and return their terminals too.

    Returns
    -------
    (G, C) or (G, C, terminals)
        ``numpy.ndarray`` of shape ``(len(TERMINALS),) * 2`` each (S, F); with ``keep_internal``,
        over the terminals then the kept internal nodes, with the terminal names those
        internal nodes sit behind (in :data:`INTERNAL` order).
    """
    import numpy as np

    terminals = list(module.TERMINALS)
    internals = list(module.INTERNAL)
    index = {name: k for k, name in enumerate(terminals + internals)}
    merged = {}
    for terminal, internal, resistance in module.series_resistances(p):
        if not resistance > 0.0:
            merged[internal] = terminal
    size = len(index)

    def node(name: str) -> int:
        return index[merged.get(name, name)]

    conductance = np.zeros((size, size))
    capacitance = np.zeros((size, size))
    for k, (source, target) in enumerate(module.OUTPUTS):
        for j, (plus, minus) in enumerate(module.CONTROLS):
            for row, sign_row in ((node(source), 1.0), (node(target), -1.0)):
                for column, sign_column in ((node(plus), 1.0), (node(minus), -1.0)):
                    conductance[row, column] += sign_row * sign_column * g[k, j]
                    capacitance[row, column] += sign_row * sign_column * cq[k, j]
    for terminal, internal, resistance in module.series_resistances(p):
        if resistance > 0.0:
            a, b = index[terminal], index[internal]
            value = 1.0 / resistance
            conductance[a, a] += value
            conductance[b, b] += value
            conductance[a, b] -= value
            conductance[b, a] -= value
    outer = list(range(len(terminals)))
    inner = [index[name] for name in internals if name not in merged]
    if keep_internal:
        behind = {inner_name: terminal for terminal, inner_name, _ in module.series_resistances(p)}
        kept = outer + inner
        return (conductance[np.ix_(kept, kept)], capacitance[np.ix_(kept, kept)],
                tuple(behind[name] for name in internals if name not in merged))
    if not inner:
        return conductance[np.ix_(outer, outer)], capacitance[np.ix_(outer, outer)]
    a0, b0 = conductance[np.ix_(outer, outer)], conductance[np.ix_(outer, inner)]
    c0, d0 = conductance[np.ix_(inner, outer)], conductance[np.ix_(inner, inner)]
    a1, b1 = capacitance[np.ix_(outer, outer)], capacitance[np.ix_(outer, inner)]
    c1, d1 = capacitance[np.ix_(inner, outer)], capacitance[np.ix_(inner, inner)]
    d0_inverse = np.linalg.inv(d0)
    g_ext = a0 - b0 @ d0_inverse @ c0
    c_ext = (a1 - b1 @ d0_inverse @ c0 - b0 @ d0_inverse @ c1
             + b0 @ d0_inverse @ d1 @ d0_inverse @ c0)
    return g_ext, c_ext


def admittance_values(module, g, cq, p) -> dict:
    """The ``small_signal`` values of a transistor: folded terminal stamp and exact internal one.

    ``G{i}_{j}``, ``C{i}_{j}`` between the terminals (:func:`terminal_admittance`; the symbolic
    analyses read these) and, with series resistances, ``internal:<terminal>`` (the position 0,
    1, ... of the node behind that terminal's resistance: a number, so batches and tolerance
    overrides carry it) with ``Y{i}_{j}``, ``Q{i}_{j}`` (S, F) over the terminals then those
    internal nodes, which :func:`circuitlab.analysis.mna.assemble` makes unknowns.

    Parameters
    ----------
    module, p
        The device module and a parameter row.
    g, cq
        Jacobian blocks at the operating point (``g`` as the AC model takes it).
    """
    conductance, capacitance = terminal_admittance(module, g, cq, p)
    count = len(module.TERMINALS)
    values: dict = {}
    for i in range(count):
        for j in range(count):
            values[f"G{i}_{j}"] = float(conductance[i, j])
            values[f"C{i}_{j}"] = float(capacitance[i, j])
    full_g, full_c, behind = terminal_admittance(module, g, cq, p, keep_internal=True)
    if behind:
        for position, terminal in enumerate(behind):
            values[f"internal:{terminal}"] = float(position)
        for i in range(len(full_g)):
            for j in range(len(full_g)):
                values[f"Y{i}_{j}"] = float(full_g[i, j])
                values[f"Q{i}_{j}"] = float(full_c[i, j])
    return values
