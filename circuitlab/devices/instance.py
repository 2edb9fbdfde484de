"""One nonlinear device placed in a circuit: what the host solver needs from it, as plain data."""

from __future__ import annotations

import importlib
from typing import Any

import numpy as np

from circuitlab.data_classes import dataclass

__all__ = ["DeviceInstance", "DeviceTable"]


class DeviceTable(dict):
    """Device kind name -> device module; a module given by its import path is imported at first use.

    A circuit with diodes and op-amps never pays for compiling the transistor and behavioral
    modules: ``table["diode"]``, ``get``, ``values`` and ``items`` import what they return.

    Examples
    --------
    >>> table = DeviceTable(math="math")
    >>> table["math"].__name__, list(table)
    ('math', ['math'])
    """

    def __getitem__(self, name: str) -> Any:
        module = dict.__getitem__(self, name)
        if isinstance(module, str):
            module = importlib.import_module(module)
            dict.__setitem__(self, name, module)
        return module

    def get(self, name: str, default: Any = None) -> Any:
        """``self[name]``, or ``default`` for an unknown kind."""
        return self[name] if name in self else default

    def values(self) -> list[Any]:  # type: ignore[override]
        """Every module, in kind order (all imported)."""
        return [self[name] for name in self]

    def items(self) -> list[tuple[str, Any]]:  # type: ignore[override]
        """``(kind, module)`` pairs, in kind order (all imported)."""
        return [(name, self[name]) for name in self]


#: device kind name -> device module, filled by :mod:`circuitlab.devices` (insertion order is
#: the kind number in the compiled kernel); kept here, below the device modules, so that a
#: device module building a :class:`DeviceInstance` never imports the package that lists it
DEVICES: DeviceTable = DeviceTable()


@dataclass(frozen=True)
class DeviceInstance:
    """A device of kind ``kind`` placed at unknowns of the host's MNA system.

    Attributes
    ----------
    element
        Designator of the element (``X1.D1``), for messages.
    kind
        Its device module's name in :data:`circuitlab.devices.DEVICES`.
    parameters
        The parameter row (the module's ``PARAMETER_NAMES``).
    controls
        ``(plus, minus)`` unknown indices of each control (``-1`` is ground).
    injections
        Per output, unknown row -> coefficient of the output current in
        ``G x = b + N c`` (``{from: -1, to: +1}`` for a current between terminals).
    stamps
        Linear ``("G" | "C", row, column, value)`` entries the host adds (series
        resistances, an op-amp's branch equation).
    labels
        A description of each output, for messages.
    """

    element: str
    kind: str
    parameters: np.ndarray
    controls: tuple[tuple[int, int], ...]
    injections: tuple[dict[int, float], ...]
    stamps: tuple[tuple[str, int, int, float], ...] = ()
    labels: tuple[str, ...] = ()

    @property
    def module(self) -> Any:
        """The device module (:data:`circuitlab.devices.DEVICES` ``[kind]``)."""
        return DEVICES[self.kind]
