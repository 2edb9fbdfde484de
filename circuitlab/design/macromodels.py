"""``[parts.opamps] X1 = { model = "FILE:SUBCKT" }``: op-amp figures measured from a macromodel.

A generic op-amp instance of the netlist (``TL074`` or ``OPAMP_1POLE``) named with a table
whose ``model`` is ``FILE:SUBCKT`` — a five-pin op-amp subcircuit (``inp inn vcc vee out``)
in a file of the design folder or of the shared ``lib/`` beside it — takes its A0, GBW,
slew rate, output swing (at ``load_ohm``, default 10 kOhm, to mid-supply) and input
common-mode range at ``[spec] rails_v`` from :func:`circuitlab.analysis.opamp_figures.measure_opamp`
(the macromodel simulated in small test benches by circuitlab's engine).  The instance
becomes the ``limited`` behavioural op-amp with those figures as its parameters, so every
analysis and check of the design sees the measured part.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

from circuitlab.analysis.opamp_figures import OpAmpFigures, measure_opamp
from circuitlab.data_classes import dataclass
from circuitlab.errors import CircuitlabError, DesignError
from circuitlab.expressions import Expression
from circuitlab.netlist.circuit import Circuit

__all__ = ["Macromodel", "read_macromodel", "measured_circuit", "KEYS", "DEFAULT_LOAD_OHM"]

#: Keys of a ``[parts.opamps]`` macromodel table.
KEYS = ("model", "load_ohm")
#: Load (to mid-supply) of the output-swing measurement when the table gives none.
DEFAULT_LOAD_OHM = 10e3


@dataclass(frozen=True)
class Macromodel:
    """One ``[parts.opamps]`` macromodel entry.

    Attributes
    ----------
    text
        ``FILE:SUBCKT`` as written in design.toml.
    path
        The resolved file.
    subcircuit
        The subcircuit's name.
    load_ohm
        Load of the swing measurement.
    figures
        The measured figures (``None`` until :func:`measured_circuit` ran).
    """

    text: str
    path: Path
    subcircuit: str
    load_ohm: float = DEFAULT_LOAD_OHM
    figures: OpAmpFigures | None = None

    @property
    def note(self) -> str:
        """How the figures were obtained, for check findings."""
        return f"figures measured from the macromodel {self.text} by circuitlab's simulator"


def read_macromodel(error: Any, folder: Path, name: str, data: dict) -> Macromodel:
    """The macromodel table of ``[parts.opamps].name``.

    Parameters
    ----------
    error
        ``error(message)`` -> the located :class:`DesignError` to raise.
    folder
        The design folder (files are read from it or from ``lib/`` beside it).
    name
        The op-amp instance.
    data
        The table.

    Returns
    -------
    Macromodel
    """
    unknown = sorted(set(data) - set(KEYS))
    if unknown:
        raise error(f"unknown key {unknown[0]!r} (allowed: {', '.join(KEYS)})")
    text = data.get("model")
    if not isinstance(text, str) or ":" not in text or not text.rpartition(":")[2].strip():
        raise error('expected model = "FILE:SUBCKT" (e.g. "../lib/ua741.lib:UA741")')
    filename, _, subcircuit = text.rpartition(":")
    folder = folder.resolve()
    path = (folder / filename).resolve()
    if not (path.is_relative_to(folder) or path.is_relative_to(folder.parent / "lib")):
        raise error(f"{filename!r} resolves outside the design folder and the shared lib/ beside it")
    if not path.is_file():
        raise error(f"macromodel file {filename!r} not found")
    load = data.get("load_ohm", DEFAULT_LOAD_OHM)
    if isinstance(load, bool) or not isinstance(load, (int, float)) or not load > 0:
        raise error(f"load_ohm must be a positive number of ohms, got {load!r}")
    return Macromodel(text=text, path=path, subcircuit=subcircuit.strip(), load_ohm=float(load))


def measured_circuit(circuit: Circuit, macromodels: dict[str, Macromodel],
                     rails: tuple[float, float] | None, error: Any) -> tuple[Circuit, dict[str, Macromodel]]:
    """The circuit with each macromodel instance as the ``limited`` op-amp of its measured figures.

    Parameters
    ----------
    circuit
        The design's netlist.
    macromodels
        Instance name -> entry (:func:`read_macromodel`).
    rails
        ``[spec] rails_v``: the figures are measured there (required).
    error
        ``error(name, message)`` -> the located :class:`DesignError` to raise.

    Returns
    -------
    tuple
        The circuit and the entries with their figures.
    """
    if not macromodels:
        return circuit, macromodels
    measured = {}
    elements = list(circuit.elements)
    for name, entry in macromodels.items():
        if rails is None:
            raise error(name, "a macromodel's figures are measured at the supply: give [spec] rails_v")
        try:
            figures = measure_opamp(entry.path, entry.subcircuit, rails, load_ohm=entry.load_ohm)
        except DesignError:
            raise
        except CircuitlabError as failure:
            raise error(name, f"cannot measure {entry.text}: {failure}") from None
        measured[name] = replace(entry, figures=figures)
        parameters = {"A0": figures.a0, "GBW": figures.gbw_hz, "SR": figures.slew,
                      "VOMIN": figures.swing[0], "VOMAX": figures.swing[1],
                      "VCMMIN": figures.common_mode[0], "VCMMAX": figures.common_mode[1]}
        for index, element in enumerate(elements):
            if element.name.upper() == name.upper():
                kept = tuple((k, v) for k, v in element.parameters if k.upper() not in parameters)
                elements[index] = replace(element, model="TL074", level="limited", parameters=kept + tuple(
                    (key, Expression.constant(value)) for key, value in parameters.items()))
    return replace(circuit, elements=tuple(elements)), measured
