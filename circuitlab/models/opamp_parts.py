"""The op-amp part library: datasheet figures of real parts (``opamp_parts.toml``).

Each :class:`OpAmpPart` gives GBW, slew rate, open-loop gain, the output swing and
input common-mode range as *headroom from each rail* (so a rail-to-rail part works
at any supply), the supply range and the input noise densities, with the datasheet
the figures come from.  :func:`limits_at` turns the headroom into absolute limits
at a design's rails, refusing rails outside the part's supply range.

A part is also an op-amp model of :data:`circuitlab.models.opamps.LIBRARY`: a
netlist may instantiate ``X1 inp inn out MCP6002`` directly, which is the
``limited`` model (single pole, slew and swing limits) with the part's figures
at its :attr:`OpAmpPart.reference_rails_v`.
"""

from __future__ import annotations

import math
import tomllib
from functools import lru_cache
from pathlib import Path

from circuitlab.data_classes import dataclass
from circuitlab.errors import DesignError

__all__ = ["OpAmpPart", "parts", "lookup_part", "limits_at", "PART_FIELDS", "DEFAULT_NOISE"]

TABLE = Path(__file__).with_name("opamp_parts.toml")

#: Every key a part of the table must give.
PART_FIELDS = ("description", "datasheet", "source_url", "channels", "gbw_hz", "slew_v_per_us",
               "a0_v_per_v", "output_headroom_v", "load_ohm", "input_headroom_v", "supply_v",
               "reference_rails_v", "en_nv_per_rthz", "noise_at_hz", "en_corner_hz", "in_fa_per_rthz",
               "basis")

#: Input noise of the generic models (OPAMP_1POLE, OPAMP_IDEAL, a netlist op-amp that is not a
#: part): a quiet general-purpose part, en = 10 nV/rtHz white and in = 1 pA/rtHz, no 1/f.
DEFAULT_NOISE = {"en": 10e-9, "en_corner_hz": 0.0, "in": 1e-12}


@dataclass(frozen=True)
class OpAmpPart:
    """Datasheet figures of one op-amp part (SI units unless the name says otherwise).

    Attributes
    ----------
    name
        Part number, upper case (``"MCP6002"``).
    description, datasheet, basis
        What it is; manufacturer, title, document and revision; which figures
        are typical and which guaranteed (or estimated).
    source_url
        Where the named datasheet revision was read (``"none: ..."`` when no
        copy of it was found, with every figure then marked estimated in basis).
    channels
        Op-amps per package.
    gbw_hz, slew_v_per_s, a0
        Gain-bandwidth product (Hz), slew rate (V/s), open-loop DC gain (V/V).
    output_headroom_v
        ``(from V-, from V+)``: the output swings to ``V- + low`` .. ``V+ - high``
        at :attr:`load_ohm`.
    input_headroom_v
        ``(from V-, from V+)``: the input common-mode range is ``V- + low`` ..
        ``V+ - high``; negative values reach beyond the rails.
    supply_v
        ``(min, max)`` total supply ``V+ - V-``.
    reference_rails_v
        The datasheet test supply ``(V-, V+)``: a netlist instance of the part
        alone (without a design's rails) is modelled there.
    en, en_corner_hz, in_
        Input voltage noise density (V/rtHz, white region), its 1/f corner
        (Hz; 0 for none), input current noise density (A/rtHz).
    """

    name: str
    description: str
    datasheet: str
    source_url: str
    basis: str
    channels: int
    gbw_hz: float
    slew_v_per_s: float
    a0: float
    output_headroom_v: tuple[float, float]
    load_ohm: float
    input_headroom_v: tuple[float, float]
    supply_v: tuple[float, float]
    reference_rails_v: tuple[float, float]
    en: float
    en_corner_hz: float
    in_: float

    @property
    def rail_to_rail_output(self) -> bool:
        """Whether the output swings within 0.1 V of both rails."""
        return max(self.output_headroom_v) <= 0.1

    @property
    def rail_to_rail_input(self) -> bool:
        """Whether the input common-mode range includes both rails."""
        return max(self.input_headroom_v) <= 0.0

    def model_defaults(self) -> dict[str, float]:
        """Parameters of the ``limited`` op-amp model at :attr:`reference_rails_v`."""
        return {"A0": self.a0, "GBW": self.gbw_hz, "SR": self.slew_v_per_s,
                **limits_at(self, self.reference_rails_v)}

    def voltage_noise_density(self, frequency):
        """``en(f) = en sqrt(1 + fc/f)`` (V/rtHz): white noise plus the 1/f region below fc."""
        import numpy as np

        frequency = np.asarray(frequency, dtype=float)
        return self.en * np.sqrt(1.0 + self.en_corner_hz / frequency)


def _pair(raw: dict, key: str, name: str) -> tuple[float, float]:
    value = raw[key]
    if not (isinstance(value, list) and len(value) == 2):
        raise ValueError(f"op-amp part {name}: {key} must be a pair of numbers")
    return float(value[0]), float(value[1])


def _part(name: str, raw: dict) -> OpAmpPart:
    missing = [key for key in PART_FIELDS if key not in raw]
    unknown = [key for key in raw if key not in PART_FIELDS]
    if missing or unknown:
        raise ValueError(f"op-amp part {name}: missing {missing}, unknown {unknown}")
    return OpAmpPart(
        name=name.upper(), description=raw["description"], datasheet=raw["datasheet"],
        source_url=raw["source_url"], basis=raw["basis"],
        channels=int(raw["channels"]), gbw_hz=float(raw["gbw_hz"]),
        slew_v_per_s=float(raw["slew_v_per_us"]) * 1e6, a0=float(raw["a0_v_per_v"]),
        output_headroom_v=_pair(raw, "output_headroom_v", name), load_ohm=float(raw["load_ohm"]),
        input_headroom_v=_pair(raw, "input_headroom_v", name), supply_v=_pair(raw, "supply_v", name),
        reference_rails_v=_pair(raw, "reference_rails_v", name),
        en=float(raw["en_nv_per_rthz"]) * 1e-9, en_corner_hz=float(raw["en_corner_hz"]),
        in_=float(raw["in_fa_per_rthz"]) * 1e-15,
    )


@lru_cache(maxsize=1)
def parts() -> dict[str, OpAmpPart]:
    """Every part of the table by upper-case name, in table order.

    Examples
    --------
    >>> table = parts()
    >>> table["MCP6002"].gbw_hz, table["TL072"].slew_v_per_s
    (1000000.0, 13000000.0)
    """
    with TABLE.open("rb") as handle:
        raw = tomllib.load(handle)
    return {name.upper(): _part(name, data) for name, data in raw.items()}


def lookup_part(name: str) -> OpAmpPart | None:
    """The part called ``name`` (case-insensitive), or ``None``.

    Parameters
    ----------
    name
        Part number (``"MCP6002"``, ``"tl072"``).

    Returns
    -------
    OpAmpPart or None
        The part, or ``None`` when the table has no such part.

    Examples
    --------
    >>> lookup_part("mcp6002").rail_to_rail_output, lookup_part("OPAMP_1POLE") is None
    (True, True)
    """
    return parts().get(name.upper())


def limits_at(part: OpAmpPart, rails_v: tuple[float, float], *, where: str = "") -> dict[str, float]:
    """Absolute output swing and input common-mode limits of ``part`` at ``rails_v``.

    Parameters
    ----------
    part
        The part.
    rails_v
        ``(V-, V+)`` in volts.
    where
        Designator for the error message (``"X1"``).

    Returns
    -------
    dict
        ``VOMIN``, ``VOMAX`` (output swing) and ``VCMMIN``, ``VCMMAX`` (input
        common-mode range), volts.

    Raises
    ------
    circuitlab.errors.DesignError
        When the supply ``V+ - V-`` is outside the part's supply range.

    Examples
    --------
    >>> limits_at(lookup_part("MCP6002"), (0.0, 3.3))  # doctest: +NORMALIZE_WHITESPACE
    {'VOMIN': 0.025, 'VOMAX': 3.275, 'VCMMIN': -0.3, 'VCMMAX': 3.5999999999999996}
    """
    low, high = (float(v) for v in rails_v)
    span = high - low
    smallest, largest = part.supply_v
    if not (math.isfinite(span) and smallest - 1e-9 <= span <= largest + 1e-9):
        raise DesignError(
            f"the rails {low:g} V .. {high:g} V ({span:g} V supply) are outside the {part.name}'s "
            f"supply range {smallest:g} V .. {largest:g} V ({part.datasheet})", element=where or None)
    out_low, out_high = part.output_headroom_v
    cm_low, cm_high = part.input_headroom_v
    return {"VOMIN": low + out_low, "VOMAX": high - out_high,
            "VCMMIN": low + cm_low, "VCMMAX": high - cm_high}
