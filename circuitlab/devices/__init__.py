"""Nonlinear device equations, one module per device kind, shared by every analysis.

Every module follows one contract (``TERMINALS`` ... ``evaluate``, ``limit``, ``noise``),
documented once in docs/devices.md: the DC Newton solver, the small-signal AC model, the
noise analysis and the compiled transient kernel read the same definition of each device.
An element class names its device with ``device_kind``; :data:`DEVICES` maps that name to
the module, and its order is the kind number in the compiled kernel.
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any

from circuitlab.devices.instance import DEVICES, DeviceInstance

__all__ = ["DEVICES", "BUILTIN", "DeviceInstance", "kind_index", "register", "unregister"]

#: device kind name -> device module (insertion order = kind number in the kernel); each module
#: is imported when first asked for (:class:`~circuitlab.devices.instance.DeviceTable`)
DEVICES.update({name: f"circuitlab.devices.{name}" for name in
                ("diode", "opamp", "bjt", "jfet", "mosfet", "behavioral", "switch")})
#: the devices of this package (those the ahead-of-time transient kernel is built for)
BUILTIN: tuple[str, ...] = tuple(DEVICES)


def __getattr__(name: str) -> Any:
    """``circuitlab.devices.bjt`` and the other device modules, imported on first access."""
    if name in BUILTIN:
        return importlib.import_module(f"circuitlab.devices.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def kind_index(name: str) -> int:
    """The kind number of device ``name``: its position in :data:`DEVICES`.

    Parameters
    ----------
    name
        A key of :data:`DEVICES`.

    Returns
    -------
    int

    Examples
    --------
    >>> kind_index("diode"), kind_index("opamp")
    (0, 1)
    """
    return list(DEVICES).index(name)


def register(name: str, module: ModuleType) -> None:
    """Add a device module (a plug-in or a test device) after the built-in ones.

    Parameters
    ----------
    name, module
        Its kind name (an element class's ``device_kind``) and a module following the contract.

    Examples
    --------
    >>> import types
    >>> register("plug_in", types.ModuleType("plug_in"))
    >>> list(DEVICES)[-1], kind_index("plug_in") >= len(BUILTIN)
    ('plug_in', True)
    >>> unregister("plug_in")
    """
    if name in DEVICES and DEVICES[name] is not module:
        raise ValueError(f"a device named {name!r} is already registered")
    DEVICES[name] = module


def unregister(name: str) -> None:
    """Remove the device :func:`register` added under kind ``name`` (nothing if none).

    Parameters
    ----------
    name
        Its kind name.

    Examples
    --------
    >>> unregister("no_such_device"); "no_such_device" in DEVICES
    False
    """
    DEVICES.pop(name, None)
