"""``c`` and ``d`` of the FSR output law from the Wheatstone bridge, and the FSR current density.

:func:`derive_bridge_constants` derives ``c`` and ``d`` symbolically (sympy,
imported on use) for the two half-bridge topologies; :func:`bridge_constants`
and :func:`bridge_output` evaluate them; :func:`implied_bridge` goes back from
fitted ``(c, d)`` to supply, reference ratio and output offset
(:class:`BridgeInference`); :func:`fsr_current_density` checks the current
through the sensor against the datasheet limit of 1 mA/cm².
"""

from __future__ import annotations

import functools
import math
from typing import Any, Literal

import numpy as np

from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError
from circuitlab.sensors.fsr.law import DEFAULT_RW, FsrParameters, _check_rw

__all__ = [
    "FSR400_ACTIVE_DIAMETER_M",
    "FSR402_ACTIVE_DIAMETER_M",
    "FSR400_ACTIVE_AREA_M2",
    "FSR402_ACTIVE_AREA_M2",
    "FSR_MAX_CURRENT_DENSITY_MA_PER_CM2",
    "BridgeDerivation",
    "BridgeInference",
    "derive_bridge_constants",
    "bridge_constants",
    "bridge_output",
    "implied_bridge",
    "fsr_current_density",
]

#: Diameter of the circular active area of an Interlink FSR 400, m.
FSR400_ACTIVE_DIAMETER_M = 5.08e-3
#: Diameter of the circular active area of an Interlink FSR 402, m.
FSR402_ACTIVE_DIAMETER_M = 14.68e-3
#: Active area of an FSR 400, m² (π·d²/4 ≈ 2.03e-5 m² = 0.203 cm²).
FSR400_ACTIVE_AREA_M2 = math.pi * FSR400_ACTIVE_DIAMETER_M**2 / 4.0
#: Active area of an FSR 402, m² (≈ 1.69e-4 m² = 1.69 cm²).
FSR402_ACTIVE_AREA_M2 = math.pi * FSR402_ACTIVE_DIAMETER_M**2 / 4.0
#: Datasheet maximum current, "1 mA/cm² of applied force" (thesis Table 3.1).
FSR_MAX_CURRENT_DENSITY_MA_PER_CM2 = 1.0

Topology = Literal["fsr_top", "fsr_bottom"]
_TOPOLOGIES = ("fsr_top", "fsr_bottom")


# ---------------------------------------------------------------------------
# c and d from the circuit
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class BridgeDerivation:
    """Symbolic result of :func:`derive_bridge_constants` (sympy expressions).

    Attributes
    ----------
    topology
        ``"fsr_top"`` or ``"fsr_bottom"``.
    vout
        ``Vout`` as a function of the symbols (before identification).
    c, d
        Expressions with ``vout == c/(Rw + R_FSR) − d`` identically.
    symbols
        Name -> sympy symbol: ``Vs`` supply, ``G`` amplifier gain, ``Rw``,
        ``R_FSR``, ``R_ref_top``, ``R_ref_bottom`` (reference half-bridge),
        ``V_offset`` (voltage at the amplifier's reference pin, added to
        the output).
    """

    topology: str
    vout: Any
    c: Any
    d: Any
    symbols: dict[str, Any]


@functools.lru_cache(maxsize=None)
def derive_bridge_constants(topology: Topology = "fsr_top") -> BridgeDerivation:
    """Derive ``c`` and ``d`` of eq. 2.2 from the bridge equations with sympy.

    Circuit (assumed; the thesis' Fig. 2.9 is not in the text): supply
    ``Vs`` across two half-bridges.  FSR half-bridge: FSR and ``Rw`` in
    series; ``"fsr_top"`` puts the FSR between ``Vs`` and the sense node
    (Rw to ground), ``"fsr_bottom"`` puts it between the sense node and
    ground.  Reference half-bridge: ``R_ref_top`` from ``Vs``,
    ``R_ref_bottom`` to ground (both ``Rw`` in the thesis).  An ideal
    difference amplifier of gain ``G`` (no bridge loading) gives
    ``Vout = G·(V_ref − V_fsr) + V_offset``.

    Kirchhoff's current law at the two nodes is solved symbolically, then
    ``d = −lim_{R_FSR→∞} Vout`` and ``c = (Vout + d)·(Rw + R_FSR)``, which
    is verified to be independent of ``R_FSR`` (that is the proof that the
    circuit has the form ``c/(Rw + R_FSR) − d``).  Results, with
    ``k = R_ref_bottom/(R_ref_top + R_ref_bottom)`` (1/2 for equal arms):

    * ``fsr_top``:    ``c = −G·Vs·Rw``, ``d = −G·k·Vs − V_offset``
      (Vout falls as the FSR resistance falls, i.e. with force);
    * ``fsr_bottom``: ``c = +G·Vs·Rw``, ``d = G·(1 − k)·Vs − V_offset``
      (Vout rises with force).
    """
    if topology not in _TOPOLOGIES:
        raise AnalysisError(f"unknown bridge topology {topology!r}; expected one of {_TOPOLOGIES}")
    import sympy as sp

    vs, gain, rw, r_fsr = sp.symbols("Vs G Rw R_FSR", positive=True)
    r_ref_top, r_ref_bottom = sp.symbols("R_ref_top R_ref_bottom", positive=True)
    v_offset = sp.Symbol("V_offset", real=True)
    v_sense, v_ref = sp.symbols("v_sense v_ref")
    top, bottom = (r_fsr, rw) if topology == "fsr_top" else (rw, r_fsr)
    equations = [
        sp.Eq((vs - v_sense) / top - v_sense / bottom, 0),
        sp.Eq((vs - v_ref) / r_ref_top - v_ref / r_ref_bottom, 0),
    ]
    solution = sp.solve(equations, [v_sense, v_ref], dict=True)[0]
    vout = sp.simplify(gain * (solution[v_ref] - solution[v_sense]) + v_offset)
    d = sp.simplify(-sp.limit(vout, r_fsr, sp.oo))
    c = sp.simplify(sp.cancel((vout + d) * (rw + r_fsr)))
    if sp.simplify(sp.diff(c, r_fsr)) != 0 or sp.simplify(vout - (c / (rw + r_fsr) - d)) != 0:
        raise AnalysisError(f"bridge output of topology {topology!r} is not of the form c/(Rw + R) - d")
    symbols = {
        "Vs": vs,
        "G": gain,
        "Rw": rw,
        "R_FSR": r_fsr,
        "R_ref_top": r_ref_top,
        "R_ref_bottom": r_ref_bottom,
        "V_offset": v_offset,
    }
    return BridgeDerivation(topology=topology, vout=vout, c=c, d=d, symbols=symbols)


@functools.lru_cache(maxsize=None)
def _bridge_functions(topology: str) -> tuple[Any, Any, Any]:
    import sympy as sp

    derivation = derive_bridge_constants(topology)  # type: ignore[arg-type]
    s = derivation.symbols
    arguments = (s["Vs"], s["G"], s["Rw"], s["R_ref_top"], s["R_ref_bottom"], s["V_offset"])
    c_function = sp.lambdify(arguments, derivation.c, "math")
    d_function = sp.lambdify(arguments, derivation.d, "math")
    vout_function = sp.lambdify(arguments + (s["R_FSR"],), derivation.vout, "numpy")
    return c_function, d_function, vout_function


def _bridge_arguments(
    supply: float, gain: float, rw: float, reference_ratio: float, output_offset: float
) -> tuple[float, ...]:
    rw = _check_rw(rw)
    if not (0.0 < reference_ratio < 1.0):
        raise AnalysisError(f"reference_ratio must be in (0, 1), got {reference_ratio!r}")
    for name, value in (("supply", supply), ("gain", gain), ("output_offset", output_offset)):
        if not math.isfinite(value):
            raise AnalysisError(f"{name} must be finite, got {value!r}")
    return (float(supply), float(gain), rw, 1.0 - reference_ratio, float(reference_ratio), float(output_offset))


def bridge_constants(
    supply: float,
    gain: float,
    rw: float = DEFAULT_RW,
    *,
    topology: Topology = "fsr_top",
    reference_ratio: float = 0.5,
    output_offset: float = 0.0,
) -> tuple[float, float]:
    """``(c, d)`` of eq. 2.2 for a bridge supply, amplifier gain and ``Rw``.

    Evaluates the expressions of :func:`derive_bridge_constants` (see there
    for the topology and the sign convention ``Vout = G·(V_ref − V_fsr)``).

    Parameters
    ----------
    supply
        Bridge supply voltage ``Vs``, V.
    gain
        Differential gain ``G``.
    rw
        Bridge resistance, Ω.
    topology
        ``"fsr_top"`` (FSR between supply and sense node) or ``"fsr_bottom"``.
    reference_ratio
        ``R_ref_bottom/(R_ref_top + R_ref_bottom)`` of the reference
        half-bridge, 0.5 for the thesis' equal arms.
    output_offset
        Voltage at the difference amplifier's reference pin, V.

    Examples
    --------
    >>> c, d = bridge_constants(1.94, 2.0)
    >>> round(c, 6), round(d, 6)
    (-8536.0, -1.94)
    """
    c_function, d_function, _ = _bridge_functions(topology)
    arguments = _bridge_arguments(supply, gain, rw, reference_ratio, output_offset)
    return float(c_function(*arguments)), float(d_function(*arguments))


def bridge_output(
    r_fsr: Any,
    supply: float,
    gain: float,
    rw: float = DEFAULT_RW,
    *,
    topology: Topology = "fsr_top",
    reference_ratio: float = 0.5,
    output_offset: float = 0.0,
) -> np.ndarray:
    """``Vout`` of the bridge and ideal difference amplifier for FSR resistance(s) ``r_fsr`` (Ω), any shape.

    Parameters
    ----------
    r_fsr
        FSR resistance(s), Ω.
    supply
        Bridge supply voltage ``Vs``, V.
    gain
        Differential gain ``G``.
    rw
        Bridge resistance, Ω.
    topology
        ``"fsr_top"`` (FSR between supply and sense node) or ``"fsr_bottom"``.
    reference_ratio
        ``R_ref_bottom/(R_ref_top + R_ref_bottom)`` of the reference half-bridge.
    output_offset
        Voltage at the difference amplifier's reference pin, V.

    Examples
    --------
    A balanced bridge (``R_FSR = Rw``) gives 0 V; half of Rw, ``G·Vs·(1/2 − 2/3)``:

    >>> float(bridge_output(2200.0, 5.0, 2.0)), round(float(bridge_output(1100.0, 5.0, 2.0)), 6)
    (0.0, -1.666667)
    """
    _, _, vout_function = _bridge_functions(topology)
    arguments = _bridge_arguments(supply, gain, rw, reference_ratio, output_offset)
    r = np.asarray(r_fsr, dtype=float)
    return np.asarray(vout_function(*arguments, r), dtype=float) * np.ones_like(r)


@dataclass(frozen=True)
class BridgeInference:
    """What a fitted (c, d) implies about the circuit (see :func:`implied_bridge`).

    Attributes
    ----------
    physical
        The parameters used (the ``a < 0`` form of the input).
    topology
        ``"fsr_top"`` if the physical ``c < 0`` (Vout falls with force), else
        ``"fsr_bottom"``.
    supply_gain_product
        ``G·Vs = |c|/Rw`` implied by ``c``, V.
    supply
        ``|c|/(Rw·G)`` for the assumed gain, V.
    reference_ratio
        ``k`` that makes ``d`` consistent with no output offset; a passive
        reference half-bridge needs ``0 < k < 1`` and the thesis' equal arms
        give 0.5.
    output_offset
        Offset at the amplifier's reference pin that makes ``d`` consistent
        with equal arms (``k = 0.5``), V.
    equal_arm_d
        The ``d`` an equal-arm bridge without offset would have, V.
    """

    physical: FsrParameters
    topology: str
    gain: float
    supply_gain_product: float
    supply: float
    reference_ratio: float
    output_offset: float
    equal_arm_d: float


def implied_bridge(parameters: FsrParameters, *, gain: float = 2.0) -> BridgeInference:
    """Infer supply, reference ratio and output offset from fitted ``(c, d)``.

    Rows with ``a > 0`` are first replaced by their exact mirror (the
    physical ``a < 0`` form, see the package docstring), so that ``c`` and
    ``d`` refer to the real FSR.  Then ``c = ∓G·Vs·Rw`` gives ``G·Vs`` and
    the topology, and ``d`` is explained either by a reference ratio ``k``
    or, with equal arms, by an output offset.

    Parameters
    ----------
    parameters
        Fitted :class:`FsrParameters` (either sign of ``a``).
    gain
        Difference-amplifier gain ``G`` assumed, to split ``G·Vs``.

    Examples
    --------
    Row "tripod (human), thumb" of Table 2.2.1 (c = −8542, d = −3.722):

    >>> from circuitlab.sensors.fsr.table import table_2_2_1
    >>> row = table_2_2_1()[0]
    >>> inference = implied_bridge(row.parameters(), gain=2.0)
    >>> inference.topology, round(inference.supply, 3), round(inference.reference_ratio, 3)
    ('fsr_top', 1.941, 0.959)
    """
    if not (math.isfinite(gain) and gain > 0):
        raise AnalysisError(f"gain must be a finite number > 0, got {gain!r}")
    physical = parameters.physical()
    rw = physical.rw
    product = abs(physical.c) / rw
    if product == 0.0:
        raise AnalysisError("c = 0: the parameters describe no bridge output")
    if physical.c < 0:
        topology = "fsr_top"
        reference_ratio = -physical.d / product  # d = -k·G·Vs - V_off with V_off = 0
        equal_arm_d = -0.5 * product
    else:
        topology = "fsr_bottom"
        reference_ratio = 1.0 - physical.d / product  # d = (1-k)·G·Vs - V_off
        equal_arm_d = 0.5 * product
    return BridgeInference(
        physical=physical,
        topology=topology,
        gain=float(gain),
        supply_gain_product=product,
        supply=product / gain,
        reference_ratio=float(reference_ratio),
        output_offset=float(equal_arm_d - physical.d),
        equal_arm_d=float(equal_arm_d),
    )


# ---------------------------------------------------------------------------
# Current density
# ---------------------------------------------------------------------------


def fsr_current_density(supply: float, rw: float, r_fsr: Any, active_area_m2: float) -> np.ndarray:
    """Current density through the FSR in mA/cm² of active area.

    In both half-bridge topologies the FSR is in series with one ``Rw``
    across the supply, so ``I = supply/(rw + r_fsr)``.  The datasheet limit
    is :data:`FSR_MAX_CURRENT_DENSITY_MA_PER_CM2` (1 mA/cm²); the worst case
    is ``r_fsr = 0`` (very high force).

    Parameters
    ----------
    supply
        Bridge supply, V.
    rw
        Series bridge resistance, Ω.
    r_fsr
        FSR resistance(s), Ω (≥ 0, any shape).
    active_area_m2
        Active area, m² (:data:`FSR400_ACTIVE_AREA_M2`,
        :data:`FSR402_ACTIVE_AREA_M2`).

    Examples
    --------
    >>> round(float(fsr_current_density(1.94, 2200.0, 0.0, FSR400_ACTIVE_AREA_M2)), 3)
    4.351
    """
    rw = _check_rw(rw)
    if not (math.isfinite(active_area_m2) and active_area_m2 > 0):
        raise AnalysisError(f"active_area_m2 must be > 0, got {active_area_m2!r}")
    r = np.asarray(r_fsr, dtype=float)
    if np.any(r < 0) or np.any(np.isnan(r)):
        raise AnalysisError("r_fsr must be >= 0 ohm")
    current_ma = 1e3 * float(supply) / (rw + r)
    return np.abs(current_ma) / (active_area_m2 * 1e4)
