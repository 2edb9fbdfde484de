"""Which swing-limited op-amps a linear DC solution drives beyond their output swing.

One test for the operating point (:mod:`circuitlab.analysis.op`), the DC families of
:mod:`circuitlab.analysis.sweep` and the Monte Carlo evaluators: an op-amp of level
``"limited"`` with ``vomax``/``vomin`` whose linear output lies outside them.  An op-amp
made ideal (``ideal`` set, as ``ideal_opamps=True`` does) is a nullor without a swing, so
it never clips.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["outside_swing"]


def outside_swing(flat: Any, solution: np.ndarray) -> dict[str, np.ndarray]:
    """Op-amp path -> where (bool, batch shape) its linear DC output lies outside its swing.

    Every op-amp that can clip is a key, except one whose output is ground.

    Parameters
    ----------
    flat, solution
        The flattened circuit; its DC solution, shape ``batch + (unknowns,)``.
    """
    found: dict[str, np.ndarray] = {}
    for element in flat.opamps():
        values = element.values
        if element.element.level != "limited" or values.get("ideal") or "vomax" not in values:
            continue
        output = flat.node(element.nodes[2])
        if output < 0:
            continue
        voltage = solution[..., output]
        found[element.path] = (voltage > values["vomax"]) | (voltage < values["vomin"])
    return found
