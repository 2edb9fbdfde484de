"""Circuit elements: immutable values plus everything each kind declares (one module per kind).

Every element is a frozen dataclass.  Its values are
:class:`~circuitlab.expressions.Expression` objects; a flattened circuit
evaluates them (to floats, numpy arrays or sympy expressions) and an analysis
calls :meth:`Element.stamp` with a *stamper* that collects matrix entries.
Each kind also reads and writes its SPICE card, names its category, symbolic
treatment, bill-of-materials role, noise sources and nonlinear device
(:mod:`circuitlab.netlist.elements.base`, which also states the MNA convention every
analysis shares); :mod:`circuitlab.netlist.registry` lists the kinds.
"""

from __future__ import annotations

from circuitlab.netlist.elements.base import GROUND, Element, Origin, Stamper
from circuitlab.netlist.elements.behavioral import BehavioralCurrent, BehavioralVoltage
from circuitlab.netlist.elements.capacitor import Capacitor
from circuitlab.netlist.elements.controlled import (
    CurrentControlledCurrentSource,
    CurrentControlledVoltageSource,
    VoltageControlledCurrentSource,
    VoltageControlledVoltageSource,
)
from circuitlab.netlist.elements.diode import Diode
from circuitlab.netlist.elements.inductor import Inductor
from circuitlab.netlist.elements.mutual import MutualInductance
from circuitlab.netlist.elements.opamp import OpAmp
from circuitlab.netlist.elements.resistor import Resistor
from circuitlab.netlist.elements.sources import CurrentSource, VoltageSource, Waveform
from circuitlab.netlist.elements.subcircuit import SubcircuitInstance
from circuitlab.netlist.elements.transistors import (
    BipolarTransistor,
    JunctionFieldEffectTransistor,
    MosfetTransistor,
)
from circuitlab.netlist.elements.switch import CurrentSwitch, VoltageSwitch

__all__ = [
    "GROUND",
    "Origin",
    "Stamper",
    "Element",
    "Resistor",
    "Capacitor",
    "Inductor",
    "MutualInductance",
    "Waveform",
    "VoltageSource",
    "CurrentSource",
    "VoltageControlledVoltageSource",
    "VoltageControlledCurrentSource",
    "CurrentControlledCurrentSource",
    "CurrentControlledVoltageSource",
    "BehavioralVoltage",
    "BehavioralCurrent",
    "Diode",
    "OpAmp",
    "VoltageSwitch",
    "CurrentSwitch",
    "SubcircuitInstance",
    "BipolarTransistor",
    "JunctionFieldEffectTransistor",
    "MosfetTransistor",
    "KINDS",
    "ELEMENT_LETTERS",
    "UNSUPPORTED_LETTERS",
]

#: every element kind circuitlab knows, in the order the registry lists them
KINDS: tuple[type[Element], ...] = (
    Resistor,
    Capacitor,
    Inductor,
    MutualInductance,
    VoltageSource,
    CurrentSource,
    VoltageControlledVoltageSource,
    VoltageControlledCurrentSource,
    CurrentControlledCurrentSource,
    CurrentControlledVoltageSource,
    BehavioralVoltage,
    BehavioralCurrent,
    Diode,
    BipolarTransistor,
    JunctionFieldEffectTransistor,
    MosfetTransistor,
    OpAmp,
    VoltageSwitch,
    CurrentSwitch,
    SubcircuitInstance,
)

#: element classes by SPICE letter: the kind that reads the card (``X`` reads as a
#: subcircuit instance, resolved to an op-amp when it names a library model)
ELEMENT_LETTERS: dict[str, type[Element]] = {kind.letter: kind for kind in KINDS if kind.reads_card}

UNSUPPORTED_LETTERS: dict[str, str] = {
    "A": "XSPICE code model",
    "T": "transmission line",
    "Z": "MESFET",
}
