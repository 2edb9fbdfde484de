"""circuitlab: design and validate the analog front ends of tactile and slip sensors.

The package is layered so that data flows one way (docs/architecture.md)::

    errors, data_classes -> values, budgets, constants, halfpower, tolerance_text
    -> expressions, io, parallel -> figures, models -> devices
    -> netlist (immutable data; element kinds in netlist.registry) -> analysis
    -> symbolic, sensors, dsp, design -> tolerance, checks, grasp -> explore
    -> report -> cli

Importing :mod:`circuitlab` is cheap; sub-packages are imported on use.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["Circuit", "__version__"]


def __getattr__(name: str):
    if name == "Circuit":
        from circuitlab.netlist.circuit import Circuit

        return Circuit
    raise AttributeError(f"module 'circuitlab' has no attribute {name!r}")
