"""The SPICE level-1 junction diode as a device of the contract (docs/devices.md, "Diode").

One control (the junction voltage ``u = V(anode') - V(cathode)``, behind RS) and one output
(the junction current from anode' to cathode, with its charge).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from circuitlab.constants import BOLTZMANN, ELEMENTARY_CHARGE
from circuitlab.devices.junction import dexp_limited, exp_limited, pnjlim

__all__ = ["TERMINALS", "INTERNAL", "CONTROLS", "OUTPUTS", "PARAMETER_NAMES", "DEFAULTS",
           "diode_current", "diode_charge", "evaluate", "limit", "initial_controls",
           "series_resistances", "parameters", "model_parameters", "small_signal", "noise"]

TERMINALS = ("anode", "cathode")
INTERNAL = ("anode'",)
CONTROLS = (("anode'", "cathode"),)
OUTPUTS = (("anode'", "cathode"),)
PARAMETER_NAMES = ("is", "vte", "bv", "gmin", "cjo", "vj", "m", "tt", "fc", "f1", "f2", "f3",
                   "vcrit", "rs", "kf", "af", "temp")
# indices into the parameter row (numba reads module integer constants as literals)
P_IS, P_VTE, P_BV, P_GMIN, P_CJO, P_VJ, P_M, P_TT, P_FC, P_F1, P_F2, P_F3 = range(12)
P_VCRIT, P_RS, P_KF, P_AF, P_TEMP = range(12, 17)
#: (terminal, internal, row index) of RS
_SERIES = (("anode", "anode'", P_RS),)

#: ngspice defaults of the level-1 diode model parameters (BV: no breakdown)
DEFAULTS = {"is": 1e-14, "n": 1.0, "rs": 0.0, "cjo": 0.0, "vj": 1.0, "m": 0.5, "tt": 0.0,
            "bv": math.inf, "ibv": 1e-3, "fc": 0.5, "eg": 1.11, "xti": 3.0, "kf": 0.0, "af": 1.0}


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
        e = exp_limited(u / vte)
        current = saturation * (e - 1.0)
        conductance = saturation * dexp_limited(u / vte) / vte
    elif u >= -breakdown:
        arg = 3.0 * vte / (u * math.e)
        arg = arg * arg * arg
        current = -saturation * (1.0 + arg)
        conductance = saturation * 3.0 * arg / u
    else:
        x = -(breakdown + u) / vte
        e = exp_limited(x)
        current = -saturation * e
        conductance = saturation * dexp_limited(x) / vte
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


def evaluate(u, p, c, g, q, cq):
    """The contract's ``evaluate`` (docs/devices.md): :func:`diode_current`, :func:`diode_charge`.

    Parameters
    ----------
    u
        ``[junction voltage]`` (V).
    p
        Parameter row (:data:`PARAMETER_NAMES`).
    c, g, q, cq
        Written: ``c[0]`` current (A, gmin included), ``g[0, 0]`` = dc/du (S),
        ``q[0]`` charge (C), ``cq[0, 0]`` = dq/du (F).

    Examples
    --------
    >>> row = parameters({"is": 1e-14}, {}, 27.0, 27.0)
    >>> c, g, q, cq = np.zeros(1), np.zeros((1, 1)), np.zeros(1), np.zeros((1, 1))
    >>> evaluate(np.array([0.0]), row, c, g, q, cq)
    >>> float(c[0]), float(q[0])
    (0.0, 0.0)
    """
    i, conductance, i0, g0 = diode_current(u[0], p[P_IS], p[P_VTE], p[P_BV], p[P_GMIN])
    charge, capacitance = diode_charge(u[0], i0, g0, p[P_CJO], p[P_VJ], p[P_M], p[P_TT], p[P_FC],
                                       p[P_F1], p[P_F2], p[P_F3])
    c[0] = i
    g[0, 0] = conductance
    q[0] = charge
    cq[0, 0] = capacitance


def limit(u_new, u_old, p, out):
    """pnjlim on the junction voltage, on ``-(u + bv)`` in breakdown; True if limited.

    Breakdown is ``new < min(0, -bv + 10 vte)``: there the junction mirrors the forward one.

    Parameters
    ----------
    u_new, u_old
        ``[junction voltage]`` of the Newton step and of the previous iterate (V).
    p, out
        Parameter row; ``out[0]``, the voltage to use (written, V).
    """
    new = u_new[0]
    old = u_old[0]
    vte = p[P_VTE]
    breakdown = p[P_BV]
    if breakdown < 1e300 and new < min(0.0, -breakdown + 10.0 * vte):
        value, limited = pnjlim(-(new + breakdown), -(old + breakdown), vte, p[P_VCRIT])
        out[0] = -(value + breakdown)
        return limited
    value, limited = pnjlim(new, old, vte, p[P_VCRIT])
    out[0] = value
    return limited


def initial_controls(p, out) -> bool:
    """The first Newton iterate from zero: the junction at vcrit (SPICE MODEINITJCT); True.

    Parameters
    ----------
    p, out
        Parameter row; ``out[0] = vcrit`` (written, V).

    Examples
    --------
    >>> out, vt = np.zeros(1), BOLTZMANN * 300.15 / ELEMENTARY_CHARGE
    >>> initial_controls(parameters({"is": 1e-14}, {}, 27.0, 27.0), out)
    True
    >>> math.isclose(out[0], vt * math.log(vt / (math.sqrt(2) * 1e-14)))  # vcrit = vt ln(vt / (sqrt 2 IS))
    True
    """
    out[0] = p[P_VCRIT]
    return True


def series_resistances(p) -> tuple[tuple[str, str, float], ...]:
    """``(("anode", "anode'", RS),)``: RS = 0 merges the internal anode into the anode.

    Parameters
    ----------
    p
        Parameter row (:data:`PARAMETER_NAMES`).

    Examples
    --------
    >>> series_resistances(parameters({"rs": 10.0}, {}, 27.0, 27.0))
    (('anode', "anode'", 10.0),)
    """
    # as semiconductor.series_resistors does, without importing the transistors' helpers
    return tuple((terminal, internal, float(p[index])) for terminal, internal, index in _SERIES)


class ModelParameters(dict):
    """A ``.model`` card's lower-case parameters (a dict of floats) that remembers the model name."""

    def __init__(self, name: str, values: Mapping[str, float]) -> None:
        super().__init__(values)
        self.name = name


def _model(model: Mapping[str, float]):
    from circuitlab.models.diodes import from_parameters

    # BV = inf (no breakdown) and an absent TNOM are the model's defaults, not values
    given = {key: value for key, value in model.items()
             if not (key in ("bv", "tnom") and not math.isfinite(value))}
    return from_parameters(getattr(model, "name", "D"), given)


def parameters(model: Mapping[str, float], instance: Mapping[str, float], temperature: float,
               nominal: float) -> np.ndarray:
    """The parameter row of one diode at ``temperature`` (degC), TNOM ``nominal`` (degC).

    Parameters
    ----------
    model
        Lower-case ``.model D`` parameters (missing ones at :data:`DEFAULTS`; ``tnom``
        overrides ``nominal``).
    instance
        ``area`` (default 1) and ``gmin`` (S, the host's junction shunt; default 0).
    temperature, nominal
        Simulation temperature and default TNOM (degC).

    Returns
    -------
    numpy.ndarray
        Row of :data:`PARAMETER_NAMES`.

    Raises
    ------
    NetlistError
        For an invalid area, parameter or temperature.

    Examples
    --------
    >>> row = parameters({"is": 1e-14, "rs": 10.0}, {"area": 2.0}, 27.0, 27.0)
    >>> math.isclose(row[P_IS], 2e-14), float(row[P_RS])
    (True, 5.0)
    """
    return row_of(_model(model), instance, temperature, nominal)


def row_of(diode: Any, instance: Mapping[str, float], temperature: float, nominal: float) -> np.ndarray:
    """The parameter row of one instance of a :class:`~circuitlab.models.diodes.DiodeModel`."""
    from circuitlab.constants import CELSIUS_TO_KELVIN

    scaled = diode.instance(float(instance.get("area", 1.0)), temperature=temperature, nominal=nominal)
    row = np.zeros(len(PARAMETER_NAMES))
    for index, name in enumerate(PARAMETER_NAMES):
        if name in scaled:
            row[index] = scaled[name]
    row[P_GMIN] = float(instance.get("gmin", 0.0))
    row[P_KF] = diode.flicker_coefficient
    row[P_AF] = diode.flicker_exponent
    row[P_TEMP] = float(temperature) + CELSIUS_TO_KELVIN
    return row


def model_parameters(circuit: Any, name: str, *, element: str | None = None,
                     env: Mapping[str, Any] | None = None, origin: Any = None) -> ModelParameters:
    """The ``.model`` parameters (lower case) of diode model ``name``, a preset when not defined.

    Parameters
    ----------
    circuit, name
        The :class:`~circuitlab.netlist.circuit.Circuit` holding the cards, and the model name.
    element, env, origin
        Designator, ``.param`` values and card origin, for error messages and expressions.
    """
    from circuitlab.models.diodes import diode_model

    diode = diode_model(circuit, name, element=element, env=env, origin=origin)
    values = {"is": diode.saturation_current, "n": diode.emission_coefficient,
              "rs": diode.series_resistance, "cjo": diode.junction_capacitance,
              "vj": diode.junction_potential, "m": diode.grading_coefficient, "tt": diode.transit_time,
              "bv": math.inf if diode.breakdown_voltage is None else diode.breakdown_voltage,
              "ibv": diode.breakdown_current, "fc": diode.depletion_coefficient,
              "eg": diode.activation_energy, "xti": diode.saturation_exponent,
              "kf": diode.flicker_coefficient, "af": diode.flicker_exponent}
    if diode.nominal_temperature is not None:
        values["tnom"] = diode.nominal_temperature
    return ModelParameters(diode.name, values)


def small_signal(g, cq, p) -> dict[str, float]:
    """The AC stamp: ``conductance``, ``capacitance`` with RS folded in (docs/devices.md, "Diode").

    With RS > 0 also ``internal:anode`` (position 0) and the exact stamp ``Y{i}_{j}``,
    ``Q{i}_{j}`` over (anode, cathode, anode'), which :func:`circuitlab.analysis.mna.assemble`
    uses.

    Parameters
    ----------
    g, cq
        Jacobian blocks ``dc/du`` and ``dq/du`` (1 x 1) at the operating point.
    p
        Parameter row (:data:`PARAMETER_NAMES`).
    """
    factor = 1.0 / (1.0 + p[P_RS] * g[0, 0])
    values = {"conductance": float(g[0, 0] * factor), "capacitance": float(cq[0, 0] * factor * factor)}
    if p[P_RS] > 0:  # the exact stamp over (anode, cathode, anode'), RS as its own branch
        conductance, capacitance = float(g[0, 0]), float(cq[0, 0])
        series = 1.0 / float(p[P_RS])
        stamp_g = ((series, 0.0, -series), (0.0, conductance, -conductance),
                   (-series, -conductance, series + conductance))
        stamp_c = ((0.0, 0.0, 0.0), (0.0, capacitance, -capacitance), (0.0, -capacitance, capacitance))
        values["internal:anode"] = 0.0
        for i in range(3):
            for j in range(3):
                values[f"Y{i}_{j}"] = stamp_g[i][j]
                values[f"Q{i}_{j}"] = stamp_c[i][j]
    return values


def noise(u, p, c, g) -> list[tuple[Any, str, Callable[[float], float]]]:
    """Shot ``2 q |I|``, flicker ``KF |I|^AF / f`` (KF > 0) on output 0 and ``4kT/RS`` (RS > 0).

    Parameters
    ----------
    u, p, c, g
        Controls, parameter row, output currents and Jacobian at the operating point.

    Examples
    --------
    >>> row = parameters({"is": 1e-14, "rs": 10.0}, {}, 27.0, 27.0)
    >>> [(where, kind) for where, kind, psd in noise(None, row, np.array([1e-3]), None)]
    [(0, 'shot'), (('anode', "anode'"), 'rs')]
    """
    from circuitlab.devices.semiconductor import flicker, series_noise, white

    current = abs(float(c[0]))
    sources: list[tuple[Any, str, Callable[[float], float]]] = [
        (0, "shot", white(2 * ELEMENTARY_CHARGE * current))]
    if p[P_KF] > 0:
        sources.append((0, "flicker", flicker(p[P_KF] * current ** p[P_AF])))
    return sources + series_noise(p, _SERIES, 4 * BOLTZMANN * p[P_TEMP], kind="rs")
