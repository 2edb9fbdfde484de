"""The op-amp library: models circuitlab solves natively and writes for ngspice.

An ``X`` instance whose subcircuit name is one of :data:`LIBRARY` (and which
the netlist does not define itself) becomes an :class:`~circuitlab.netlist.elements.OpAmp`.
When a circuit is written with :meth:`Circuit.to_spice`, the behavioural
subcircuit text below is appended so that ngspice runs the same model.

Besides the generic models (ideal, single-pole, TL074) every part of the part
library (:mod:`circuitlab.models.opamp_parts`: TL072, LM358, MCP6002...) is a
``limited`` model with the part's datasheet figures at its reference rails.
"""

from __future__ import annotations

from circuitlab.data_classes import dataclass
from circuitlab.models.opamp_parts import parts

__all__ = ["OpAmpModel", "LIBRARY", "lookup"]


@dataclass(frozen=True)
class OpAmpModel:
    """A library op-amp model.

    Attributes
    ----------
    name
        Subcircuit name (upper case) used in netlists.
    level
        ``"ideal"``, ``"single_pole"`` or ``"limited"``.
    defaults
        Default parameters (SI units): ``A0`` (V/V), ``GBW`` (Hz), ``SR`` (V/s),
        ``VOMAX``/``VOMIN`` output swing (V), ``VCMMIN``/``VCMMAX`` input
        common-mode range (V).
    spice
        The ngspice subcircuit text.
    """

    name: str
    level: str
    defaults: dict[str, float]
    spice: str
    description: str = ""


_IDEAL = """\
.subckt OPAMP_IDEAL inp inn out
* ideal op-amp (nullor); ngspice approximates it with a gain of 1e9
E1 out 0 inp inn 1e9
.ends OPAMP_IDEAL
"""

_SINGLE_POLE = """\
.subckt OPAMP_1POLE inp inn out params: A0=2e5 GBW=3e6
* single-pole op-amp: A(s) = A0 / (1 + s A0 / (2 pi GBW))
G1 0 p inp inn 1
Rp p 0 {A0}
Cp p 0 {1/(6.283185307179586*GBW)}
E1 out 0 p 0 1
.ends OPAMP_1POLE
"""

_TL074 = """\
.subckt TL074 inp inn out params: A0=2e5 GBW=3e6 SR=13e6 VOMAX=13.5 VOMIN=-13.5 VCMMIN=-12 VCMMAX=15
* TL074 behavioural model (datasheet typ.), the equations circuitlab solves natively:
*   Cp dp/dt = Imax tanh((v+ - v-)/Imax) - p/A0 - Iclamp(p),  out = p
*   Cp = 1/(2 pi GBW): unity-gain transconductance, DC gain A0, pole GBW/A0;
*   Imax = SR*Cp: the slew rate; Iclamp = 1000*Imax*(max(p-VOMAX,0)+min(p-VOMIN,0)) holds p
*   within 1 mV of the swing limits (no integrator wind-up, fast recovery from clipping).
*   VCMMIN/VCMMAX (input common-mode range) are used by design checks only.
B1 0 p I = ({SR/(6.283185307179586*GBW)})*tanh((v(inp)-v(inn))/({SR/(6.283185307179586*GBW)}))
Rp p 0 {A0}
Cp p 0 {1/(6.283185307179586*GBW)}
B2 p 0 I = ({1000*SR/(6.283185307179586*GBW)})*(max(v(p)-({VOMAX}),0)+min(v(p)-({VOMIN}),0))
E1 out 0 p 0 1
.ends TL074
"""

LIBRARY: dict[str, OpAmpModel] = {
    "OPAMP_IDEAL": OpAmpModel("OPAMP_IDEAL", "ideal", {}, _IDEAL, "ideal op-amp (nullor)"),
    "OPAMP_1POLE": OpAmpModel(
        "OPAMP_1POLE", "single_pole", {"A0": 2e5, "GBW": 3e6}, _SINGLE_POLE,
        "single-pole op-amp (A0, GBW)",
    ),
    "TL074": OpAmpModel(
        "TL074",
        "limited",
        {"A0": 2e5, "GBW": 3e6, "SR": 13e6, "VOMAX": 13.5, "VOMIN": -13.5,
         "VCMMIN": -12.0, "VCMMAX": 15.0},
        _TL074,
        "TL074 (TI datasheet typ.): GBW 3 MHz, SR 13 V/us, A0 200 V/mV, swing +/-13.5 V at +/-15 V",
    ),
}


def _part_spice(name: str, defaults: dict[str, float]) -> str:
    """The TL074 behavioural subcircuit with another part's name and parameter defaults."""
    header = f".subckt {name} inp inn out params: " + " ".join(
        f"{key}={value:.10g}" for key, value in defaults.items())
    body = _TL074.splitlines()[1:]
    body[0] = f"* {name}: the limited behavioural model of TL074 with this part's datasheet figures"
    body[-1] = f".ends {name}"
    return "\n".join([header, *body]) + "\n"


for _part in parts().values():
    if _part.name not in LIBRARY:
        _defaults = _part.model_defaults()
        LIBRARY[_part.name] = OpAmpModel(
            _part.name, "limited", _defaults, _part_spice(_part.name, _defaults),
            f"{_part.name} ({_part.datasheet}): GBW {_part.gbw_hz / 1e6:g} MHz, "
            f"SR {_part.slew_v_per_s / 1e6:g} V/us, A0 {_part.a0:g}",
        )


def lookup(name: str) -> OpAmpModel | None:
    """The library model called ``name`` (case-insensitive), or ``None``.

    Parameters
    ----------
    name
        Subcircuit name as an ``X`` instance uses it (``"TL074"``,
        ``"opamp_1pole"``).

    Returns
    -------
    OpAmpModel or None
        The entry of :data:`LIBRARY`, or ``None`` if ``name`` is not a library
        op-amp (the netlist must then define the subcircuit).

    Examples
    --------
    >>> model = lookup("tl074")
    >>> model.level, model.defaults["GBW"], lookup("LM358").defaults["GBW"], lookup("LM999") is None
    ('limited', 3000000.0, 700000.0, True)
    """
    return LIBRARY.get(name.upper())
