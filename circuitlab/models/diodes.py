"""SPICE level-1 junction diode: model parameters from ``.model NAME D(...)`` cards.

Supported parameters (SPICE names, SI units, defaults as in ngspice):

=====  =========================================  ========
IS     saturation current (A)                     1e-14
N      emission coefficient                       1
RS     series resistance (ohm)                    0
CJO    zero-bias junction capacitance (F)         0
VJ     junction potential (V)                     1
M      grading coefficient                        0.5
TT     transit time (s)                           0
BV     reverse breakdown voltage (V, positive)    none
IBV    current at the breakdown voltage (A)       1e-3
FC     forward-bias depletion capacitance coeff.  0.5
EG     activation energy (eV), IS(T)              1.11
XTI    saturation-current temperature exponent    3
TNOM   parameter measurement temperature (degC)   27
KF     flicker-noise coefficient (noise only)     0
AF     flicker-noise exponent (noise only)        1
=====  =========================================  ========

Aliases accepted: ``CJ0``/``CJ`` for CJO, ``PB`` for VJ, ``MJ`` for M,
``LEVEL=1``.  Vendor bookkeeping fields (``IAVE``, ``VPK``) are ignored.  Any
other parameter (``IKF``, ``ISR``, the temperature coefficients ``TCV``,
``TRS``, ``TM1``, ``TTT1``...) is named in a
:class:`~circuitlab.errors.NetlistError`, because silently dropping it would
simulate a different part.

Temperature (:meth:`DiodeModel.instance` with ``temperature=``) follows ngspice's ``DIOtemp``
(level 1); the equations and the constants: docs/models.md, "Diode temperature".
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import fields
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # annotations only: importing numpy.typing costs every board's run about 1.4 ms
    from numpy.typing import ArrayLike, NDArray

from circuitlab.constants import BOLTZMANN, CELSIUS_TO_KELVIN, ELEMENTARY_CHARGE, NOMINAL_TEMPERATURE
from circuitlab.data_classes import dataclass
from circuitlab.errors import CircuitlabError, NetlistError, SpecificationError

__all__ = [
    "DiodeModel",
    "DiodeLaw",
    "DIODE_LIBRARY",
    "BOLTZMANN",
    "CHARGE",
    "NOMINAL_TEMPERATURE",
    "THERMAL_VOLTAGE",
    "diode_model",
    "from_parameters",
    "lookup",
]

CHARGE = ELEMENTARY_CHARGE
THERMAL_VOLTAGE = BOLTZMANN / CHARGE * NOMINAL_TEMPERATURE

_ALIASES = {"CJ0": "CJO", "CJ": "CJO", "PB": "VJ", "MJ": "M"}
_IGNORED = {"IAVE", "VPK"}
_FIELDS = {"IS": "saturation_current", "N": "emission_coefficient", "RS": "series_resistance",
           "CJO": "junction_capacitance", "VJ": "junction_potential", "M": "grading_coefficient",
           "TT": "transit_time", "BV": "breakdown_voltage", "IBV": "breakdown_current",
           "FC": "depletion_coefficient", "EG": "activation_energy", "XTI": "saturation_exponent",
           "TNOM": "nominal_temperature", "KF": "flicker_coefficient", "AF": "flicker_exponent"}


@dataclass(frozen=True)
class DiodeModel:
    """Parameters of a SPICE level-1 diode (per unit area).

    Attributes
    ----------
    name
        Model name as written in the netlist.
    saturation_current, emission_coefficient, series_resistance, junction_capacitance,
    junction_potential, grading_coefficient, transit_time, breakdown_voltage,
    breakdown_current, depletion_coefficient
        IS, N, RS, CJO, VJ, M, TT, BV (``None``: no breakdown), IBV, FC.
    activation_energy, saturation_exponent, nominal_temperature
        EG (eV), XTI and TNOM (degC; ``None``: the simulation's nominal
        temperature, 27 degC unless ``.options tnom=`` says otherwise).
    flicker_coefficient, flicker_exponent
        KF and AF: flicker noise ``KF I^AF / f`` (A^2/Hz) of the noise analysis.
    """

    name: str = "D"
    saturation_current: float = 1e-14
    emission_coefficient: float = 1.0
    series_resistance: float = 0.0
    junction_capacitance: float = 0.0
    junction_potential: float = 1.0
    grading_coefficient: float = 0.5
    transit_time: float = 0.0
    breakdown_voltage: float | None = None
    breakdown_current: float = 1e-3
    depletion_coefficient: float = 0.5
    activation_energy: float = 1.11
    saturation_exponent: float = 3.0
    nominal_temperature: float | None = None
    flicker_coefficient: float = 0.0
    flicker_exponent: float = 1.0

    def __post_init__(self) -> None:
        checks = [
            ("IS", self.saturation_current > 0, "must be positive"),
            ("N", self.emission_coefficient > 0, "must be positive"),
            ("RS", self.series_resistance >= 0, "must not be negative"),
            ("CJO", self.junction_capacitance >= 0, "must not be negative"),
            ("VJ", self.junction_potential > 0, "must be positive"),
            ("M", 0 <= self.grading_coefficient < 1, "must be in [0, 1)"),
            ("TT", self.transit_time >= 0, "must not be negative"),
            ("IBV", self.breakdown_current > 0, "must be positive"),
            ("FC", 0 <= self.depletion_coefficient < 1, "must be in [0, 1)"),
            ("EG", self.activation_energy > 0, "must be positive"),
            ("KF", self.flicker_coefficient >= 0, "must not be negative"),
            ("AF", self.flicker_exponent > 0, "must be positive"),
        ]
        if self.nominal_temperature is not None:
            checks.append(("TNOM", self.nominal_temperature > -CELSIUS_TO_KELVIN,
                           "must be above absolute zero (-273.15 degC)"))
        if self.breakdown_voltage is not None:
            checks.append(("BV", self.breakdown_voltage > 0, "must be positive"))
        for name, ok, what in checks:
            if not ok:
                raise NetlistError(f"diode model {self.name}: {name} {what}", element=f".model {self.name}")

    @property
    def thermal_voltage(self) -> float:
        """N * kT/q at 27 degC (V)."""
        return self.emission_coefficient * THERMAL_VOLTAGE

    def instance(self, area: float = 1.0, *, temperature: float = 27.0,
                 nominal: float = 27.0) -> dict[str, float]:
        """Area-scaled, temperature-adjusted parameters of one diode, as the solvers use them.

        Parameters
        ----------
        area
            Area factor (scales IS, CJO and 1/RS; not IBV, as ngspice level 1).
        temperature
            Simulation temperature in degC (``.temp``; default 27).
        nominal
            TNOM in degC for a model without its own ``TNOM`` (``.options
            tnom=``; default 27).

        Returns
        -------
        dict
            ``is``, ``vte`` (N kT/q), ``rs``, ``cjo``, ``vj``, ``m``, ``tt``,
            ``fc``, ``bv`` (effective breakdown voltage matched to IBV, or
            ``inf``), ``vcrit`` (pnjlim critical voltage), ``f1``, ``f2``,
            ``f3``, at ``temperature`` (see the module docstring).

        Examples
        --------
        >>> hot = DiodeModel(saturation_current=1e-14).instance(temperature=85.0)
        >>> round(hot["is"] / 1e-14), round(hot["vte"] / THERMAL_VOLTAGE, 4)  # IS grows ~1800x
        (1772, 1.1932)
        """
        if not area > 0:
            raise NetlistError(f"diode area must be positive (got {area})")
        kelvin = float(temperature) + CELSIUS_TO_KELVIN
        tnom = (self.nominal_temperature if self.nominal_temperature is not None else nominal)
        tnom_kelvin = float(tnom) + CELSIUS_TO_KELVIN
        if not (kelvin > 0 and tnom_kelvin > 0):
            raise NetlistError(f"diode model {self.name}: temperatures must be above absolute zero "
                               f"(got {temperature:g} degC, TNOM {tnom:g} degC)")
        try:
            parameters = self._scaled(area, kelvin, tnom_kelvin)
        except (OverflowError, ValueError, ZeroDivisionError):
            parameters = {"is": math.nan}
        if not all(math.isfinite(value) for key, value in parameters.items() if key != "bv"):
            # e.g. ``.temp 1e308``: exp() of the saturation-current law, or T^2 of the band gap
            raise NetlistError(
                f"diode model {self.name}: its temperature scaling breaks down at {temperature:g} degC "
                f"(TNOM {tnom:g} degC): the saturation current or junction parameters overflow or "
                "vanish there; use a temperature within the model's range")
        return parameters

    def _scaled(self, area: float, kelvin: float, tnom_kelvin: float) -> dict[str, float]:
        """The parameters of :meth:`instance` at ``kelvin`` (may overflow: the caller checks)."""
        vt = BOLTZMANN / CHARGE * kelvin
        n = self.emission_coefficient
        vte = n * vt
        m, fc = self.grading_coefficient, self.depletion_coefficient
        ratio = kelvin / tnom_kelvin
        saturation = self.saturation_current * area * math.exp(
            (ratio - 1.0) * self.activation_energy / vte
            + self.saturation_exponent / n * math.log(ratio))
        vj, cjo = _junction_at(self.junction_potential, self.junction_capacitance * area, m,
                               kelvin, tnom_kelvin)
        xfc = math.log(1 - fc)
        f1 = vj * (1 - math.exp((1 - m) * xfc)) / (1 - m)  # before the FC*VJ <= 1 limit, as ngspice
        if fc * vj > 1.0:
            vj = 1.0 / fc
        breakdown = math.inf
        if self.breakdown_voltage is not None:
            breakdown = _matched_breakdown(self.breakdown_voltage, self.breakdown_current,
                                           saturation, vt, vte)
        return {
            "is": saturation,
            "vte": vte,
            "rs": self.series_resistance / area,
            "cjo": cjo,
            "vj": vj,
            "m": m,
            "tt": self.transit_time,
            "fc": fc,
            "bv": breakdown,
            "vcrit": vte * math.log(vte / (math.sqrt(2.0) * saturation)),
            "f1": f1,
            "f2": math.exp((1 + m) * xfc),
            "f3": 1 - fc * (1 + m),
        }

    def to_spice(self) -> str:
        """The ``.model`` card of this diode."""
        parts = []
        for spice_name, attribute in _FIELDS.items():
            value = getattr(self, attribute)
            default = next(f.default for f in fields(self) if f.name == attribute)
            if value is not None and value != default:
                parts.append(f"{spice_name}={value:.10g}")
        return f".model {self.name} D({' '.join(parts)})"


def _band_gap_factor(kelvin: float) -> float:
    """ngspice's ``pbfact``: the junction-potential shift of silicon at ``kelvin`` (V)."""
    vt = BOLTZMANN / CHARGE * kelvin
    gap = 1.16 - (7.02e-4 * kelvin * kelvin) / (kelvin + 1108)
    arg = -gap / (2 * BOLTZMANN * kelvin) + 1.1150877 / (BOLTZMANN * (2 * NOMINAL_TEMPERATURE))
    return -2 * vt * (1.5 * math.log(kelvin / NOMINAL_TEMPERATURE) + CHARGE * arg)


def _junction_at(vj: float, cjo: float, m: float, kelvin: float,
                 tnom_kelvin: float) -> tuple[float, float]:
    """Junction potential and zero-bias capacitance at ``kelvin`` (ngspice DIOtemp, TLEVC = 0)."""
    reference = NOMINAL_TEMPERATURE
    fact1 = tnom_kelvin / reference
    pbo = (vj - _band_gap_factor(tnom_kelvin)) / fact1
    old = (vj - pbo) / pbo
    capacitance = cjo / (1 + m * (400e-6 * (tnom_kelvin - reference) - old))
    potential = _band_gap_factor(kelvin) + kelvin / reference * pbo
    new = (potential - pbo) / pbo
    capacitance *= 1 + m * (400e-6 * (kelvin - reference) - new)
    return potential, capacitance


def _matched_breakdown(bv: float, ibv: float, saturation: float, vt: float, vte: float) -> float:
    """Breakdown voltage adjusted so the reverse current at -BV is IBV (as ngspice diotemp).

    ``vt`` is kT/q, ``vte`` the breakdown emission voltage (NBV = N by default).
    IBV is not scaled by the area (ngspice level 1).
    """
    current = ibv
    if current < saturation * bv / vt:
        return bv
    # ngspice diotemp's iteration: tolerance reltol (its default 1e-3) times IBV, at most 25 steps
    tolerance = 1e-3 * current
    x = bv - vte * math.log(1 + current / saturation)
    for _ in range(25):
        x = bv - vte * math.log(current / saturation + 1 - x / vt)
        matched = saturation * (math.exp((bv - x) / vte) - 1 + x / vt)
        if abs(matched - current) <= tolerance:
            break
    return x


def from_parameters(name: str, parameters: Mapping[str, float]) -> DiodeModel:
    """A :class:`DiodeModel` from SPICE parameter names (case-insensitive).

    Parameters
    ----------
    name
        Model name (as on the ``.model`` card), kept in the model and used in
        messages.
    parameters
        SPICE parameter name -> value in SI units (``IS``, ``N``, ``RS``,
        ``CJO``, ``VJ``, ``M``, ``TT``, ``BV``, ``IBV``, ``FC``, ``EG`` (eV),
        ``XTI``, ``TNOM`` (degC); aliases ``CJ0``/``CJ``, ``PB``, ``MJ``;
        ``LEVEL=1``; ``IAVE``/``VPK`` are ignored).  Missing parameters take
        the ngspice defaults.

    Returns
    -------
    DiodeModel

    Raises
    ------
    NetlistError
        Naming every unsupported parameter (or a ``LEVEL`` other than 1),
        and for out-of-range values (``IS <= 0``, ``M >= 1``...).

    Examples
    --------
    >>> model = from_parameters("DX", {"is": 1e-12, "n": 2, "cj0": 1e-12})
    >>> model.saturation_current, model.emission_coefficient, model.junction_capacitance
    (1e-12, 2.0, 1e-12)
    >>> from_parameters("DX", {"IKF": 1, "TCV": 1e-3})
    Traceback (most recent call last):
    ...
    circuitlab.errors.NetlistError: .model DX: diode model DX: unsupported parameters IKF, TCV ...
    """
    values: dict[str, Any] = {}
    unsupported = []
    for raw_name, value in parameters.items():
        key = raw_name.upper()
        key = _ALIASES.get(key, key)
        if key in _IGNORED:
            continue
        if key == "LEVEL":
            if float(value) != 1:
                unsupported.append(f"LEVEL={value:g}")
            continue
        if key not in _FIELDS:
            unsupported.append(raw_name.upper())
            continue
        values[_FIELDS[key]] = float(value)
    if unsupported:
        plural = "s" if len(unsupported) > 1 else ""
        raise NetlistError(
            f"diode model {name}: unsupported parameter{plural} {', '.join(unsupported)} "
            f"(supported: {' '.join(_FIELDS)})", element=f".model {name}")
    return DiodeModel(name=name, **values)


#: preset diodes used when a netlist names a model it does not define
DIODE_LIBRARY: dict[str, DiodeModel] = {
    # the 1N4148 card of ../shared/reference/ngspice/slip_tran.cir
    "D1N4148": DiodeModel(name="D1N4148", saturation_current=2.52e-9, emission_coefficient=1.752,
                          series_resistance=0.568, junction_capacitance=4e-12,
                          grading_coefficient=0.4, transit_time=20e-9),
}
DIODE_LIBRARY["1N4148"] = DIODE_LIBRARY["D1N4148"]


@dataclass(frozen=True)
class DiodeLaw:
    """The DC law of one diode: Shockley with series resistance, ``V = N Vt ln(1 + I/IS) + RS I``.

    The parameters of one instance (:meth:`from_model`); the envelope detector of
    :mod:`circuitlab.dsp.envelope` and the diode-drop check use it, and the circuit
    solvers stamp the same law (:mod:`circuitlab.devices.diode`).

    Attributes
    ----------
    saturation_current
        ``IS`` in A.
    emission_coefficient
        ``N``.
    series_resistance
        ``RS`` in ohm.
    temperature
        Junction temperature in K (ngspice's nominal 27 °C by default).
    """

    saturation_current: float = 2.52e-9
    emission_coefficient: float = 1.752
    series_resistance: float = 0.568
    temperature: float = 300.15

    @classmethod
    def from_model(cls, model: Any, *, area: float = 1.0, temperature: float = 27.0) -> DiodeLaw:
        """The DC law (``IS``, ``N``, ``RS``) of one diode of ``model``, ``area``, ``temperature`` (degC)."""
        # the values DiodeModel.instance gives the solvers: the envelope detector and the
        # analyses share one diode model
        instance = model.instance(area, temperature=temperature)
        return cls(saturation_current=instance["is"], emission_coefficient=model.emission_coefficient,
                   series_resistance=instance["rs"], temperature=temperature + CELSIUS_TO_KELVIN)

    @classmethod
    def d1n4148(cls) -> DiodeLaw:
        """The library 1N4148 (``slip_tran.cir``: IS = 2.52n, RS = 0.568, N = 1.752) at 27 degC."""
        return cls.from_model(DIODE_LIBRARY["D1N4148"])

    @property
    def thermal_voltage(self) -> float:
        """``k T / q`` in V."""
        return BOLTZMANN * self.temperature / ELEMENTARY_CHARGE

    @property
    def slope_voltage(self) -> float:
        """``N V_t`` in V."""
        return self.emission_coefficient * self.thermal_voltage

    def voltage(self, current: ArrayLike) -> NDArray[np.float64]:
        """Terminal voltage for a current (explicit): ``N V_t ln(1 + I/IS) + RS I``."""
        i = np.asarray(current, dtype=float)
        if np.any(i <= -self.saturation_current):
            raise SpecificationError("diode current must exceed -IS")
        return self.slope_voltage * np.log1p(i / self.saturation_current) + self.series_resistance * i

    def current(self, voltage: ArrayLike) -> NDArray[np.float64]:
        """Current for a terminal voltage, via the Wright omega function (exact)."""
        from scipy.special import wrightomega

        v = np.asarray(voltage, dtype=float)
        nvt, i_s, r_s = self.slope_voltage, self.saturation_current, self.series_resistance
        if r_s == 0:
            return i_s * np.expm1(v / nvt)
        argument = np.log(i_s * r_s / nvt) + (v + i_s * r_s) / nvt
        return (nvt / r_s) * np.real(wrightomega(argument)) - i_s



def lookup(name: str) -> DiodeModel | None:
    """The preset diode called ``name`` (case-insensitive), or ``None``.

    Parameters
    ----------
    name
        Model name as a netlist uses it (``"1N4148"``, ``"D1N4148"``).

    Returns
    -------
    DiodeModel or None
        The entry of :data:`DIODE_LIBRARY`, or ``None`` if there is no preset
        of that name.

    Examples
    --------
    >>> lookup("1n4148").saturation_current, lookup("1N4001") is None
    (2.52e-09, True)
    """
    return DIODE_LIBRARY.get(name.upper())


def preset_card(name: str) -> str | None:
    """The ``.model`` card of preset ``name`` as ngspice reads it (``None`` if no preset)."""
    from circuitlab.values import format_spice

    preset = lookup(name)
    if preset is None:
        return None
    parameters = [("IS", preset.saturation_current), ("N", preset.emission_coefficient),
                  ("RS", preset.series_resistance), ("CJO", preset.junction_capacitance),
                  ("VJ", preset.junction_potential), ("M", preset.grading_coefficient),
                  ("TT", preset.transit_time), ("FC", preset.depletion_coefficient)]
    if preset.breakdown_voltage is not None:
        parameters += [("BV", preset.breakdown_voltage), ("IBV", preset.breakdown_current)]
    text = " ".join(f"{key}={format_spice(value)}" for key, value in parameters)
    return f".model {name} D({text})"


def diode_model(circuit: Any, name: str, *, element: str | None = None,
                env: Mapping[str, Any] | None = None, origin: Any = None) -> DiodeModel:
    """The diode model ``name`` of ``circuit`` (its ``.model`` card, else a preset).

    Parameters
    ----------
    circuit, name
        A :class:`~circuitlab.netlist.circuit.Circuit`; the model name the diode uses.
    element, env
        Diode designator, for messages; ``.param`` values for parameters written as expressions.
    origin
        The diode card's origin, where an unknown model is reported (errors in the ``.model``
        card are reported at the card).

    Raises
    ------
    NetlistError
        For an unknown model name, a ``.model`` of another type, or unsupported or out-of-range
        parameters; one line with file and line.
    """
    card = circuit.model(name)
    if card is None:
        preset = lookup(name)
        if preset is None:
            where = ({"source": origin.source, "line": origin.line} if origin is not None
                     else {"source": getattr(circuit, "source", None)})
            raise NetlistError(f"unknown diode model {name!r} (define it with .model {name} D(...))",
                               element=element, **where)
        return preset
    location = {"source": card.origin.source, "line": card.origin.line} if card.origin else {}
    if card.type != "D":
        raise NetlistError(f"model {name} is of type {card.type}, not a diode (D)", element=element,
                           **location)
    try:
        parameters = {key: float(expression.evaluate(env)) for key, expression in card.parameters}
        return from_parameters(card.name, parameters)
    except CircuitlabError as error:
        raise error.located(element=f".model {card.name}", **location) from None
