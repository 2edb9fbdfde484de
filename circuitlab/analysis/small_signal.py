"""Small-signal linearization of nonlinear elements at the DC operating point.

:func:`linearize` solves the operating point and returns, per nonlinear
element, the values its linear stamp needs, so that
:func:`circuitlab.analysis.ac.ac_analysis` can treat a nonlinear circuit as
ngspice's ``.ac`` does:

* diode: ``conductance`` and ``capacitance`` of the junction (``gd``, and
  ``TT*gd`` plus the depletion capacitance).  A series resistance RS is
  folded in: ``g = gd / (1 + RS gd)``, ``c = C / (1 + RS gd)**2`` (exact at
  low frequency; the RS-C corner of a small diode lies in the GHz range).
* ``limited`` op-amp (TL074): effective ``a0`` and ``gbw`` of its
  single-pole linearization.  In the linear region they equal the model's
  A0 and GBW; with the output clipped the gain collapses, as in ngspice.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from circuitlab.analysis import devices
from circuitlab.netlist.circuit import FlatCircuit

__all__ = ["linearize"]


def linearize(flat: FlatCircuit, **options: Any) -> dict[str, dict[str, float]]:
    """Small-signal values of the nonlinear elements of ``flat`` at its operating point.

    Parameters
    ----------
    flat
        A flattened numeric circuit.
    **options
        Passed to :func:`circuitlab.analysis.nonlinear.solve_operating_point`.

    Returns
    -------
    dict
        ``{path (lower case): {"conductance": g, "capacitance": c}}`` for
        diodes and ``{path: {"a0": ..., "gbw": ...}}`` for limited op-amps.
    """
    import math

    from circuitlab.analysis.nonlinear import (
        DEFAULT_GMIN,
        _dc_waveforms,
        build_system,
        solve_dc,
        source_values,
    )

    gmin = float(options.pop("gmin", DEFAULT_GMIN))
    system = build_system(flat, gmin=gmin)
    b = system.rhs(source_values(system, waveforms=_dc_waveforms(system)))
    x, _ = solve_dc(system, b, where="operating point for the AC linearization", **options)
    u = system.port_voltages(x)
    _, g, _, cq = system.evaluate(u)
    result: dict[str, dict[str, float]] = {}
    drive: dict[str, float] = {}
    clamp: dict[str, float] = {}
    for j, port in enumerate(system.ports):
        key = port.element.lower()
        if port.kind == devices.DIODE:
            rs = 0.0
            if port.plus >= flat.size:  # internal anode node: RS between it and the anode
                rs = 1.0 / system.G[port.plus, port.plus] if system.G[port.plus, port.plus] else 0.0
            factor = 1.0 / (1.0 + rs * g[j])
            result[key] = {"conductance": float(g[j] * factor),
                           "capacitance": float(cq[j] * factor * factor)}
        elif port.kind == devices.DRIVE:
            drive[key] = float(g[j])
        else:
            clamp[key] = float(g[j])
    for key, gm in drive.items():
        values = flat.element(key).values
        a0 = float(np.asarray(values["a0"]))
        gbw = float(np.asarray(values["gbw"]))
        gc = clamp.get(key, 0.0)
        capacitance = 1.0 / (2 * math.pi * gbw)
        # (1 + A0 gc) V + s A0 Cp V = A0 gm vd  ->  single pole a0', gbw'
        effective_a0 = a0 * gm / (1.0 + a0 * gc)
        effective_gbw = gm / (2 * math.pi * capacitance)
        if effective_a0 <= 0 or effective_gbw <= 0:  # saturated input stage: keep a tiny gain
            effective_a0 = max(effective_a0, 1e-12)
            effective_gbw = max(effective_gbw, 1e-12)
        result[key] = {"a0": effective_a0, "gbw": effective_gbw}
    return result
