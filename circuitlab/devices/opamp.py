"""The swing- and slew-limited (``limited``, TL074-style) op-amp as a device of the contract.

The op-amp is written on its output branch row ``k`` as
``V(out) + A0 Cp dV(out)/dt = A0 Imax tanh(vd / Vlin) - A0 Iclamp(V(out))``
(``Cp = 1 / (2 pi GBW)``, ``Imax = SR Cp``, ``Vlin = Imax``), the exact
equations of its ngspice subcircuit in :mod:`circuitlab.models.opamps`.  Two
controls (the differential input ``vd`` and the output voltage) and two
outputs injected into row ``k`` with weights ``A0`` and ``-A0``: the input
stage ``Imax tanh(vd / Vlin)`` (the slew-rate limit) and the output-swing
clamp ``Gc (max(V - vmax, 0) + min(V - vmin, 0))``.  Because the outputs
enter a branch row rather than flow between terminals, the module has an
:func:`instance` hook that gives the host its stamps and injections.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from circuitlab.errors import NetlistError

__all__ = ["TERMINALS", "INTERNAL", "CONTROLS", "OUTPUTS", "PARAMETER_NAMES", "DEFAULTS", "CLAMP_FACTOR",
           "drive_current", "clamp_current", "evaluate", "limit", "series_resistances", "parameters",
           "small_signal", "noise", "instance"]

TERMINALS = ("inp", "inn", "out")
INTERNAL: tuple[str, ...] = ()
CONTROLS = (("inp", "inn"), ("out", "0"))
#: both outputs are injected into the op-amp's branch row (see :func:`instance`)
OUTPUTS = (("out", "0"), ("out", "0"))
PARAMETER_NAMES = ("imax", "vlin", "vmax", "vmin", "gc", "a0", "cp")
DEFAULTS: dict[str, float] = {}
#: output clamp conductance in units of the slewing current per volt:
#: the output overshoots its swing limit by 1 mV at full drive
CLAMP_FACTOR = 1000.0


def drive_current(u: float, imax: float, vlin: float):
    """Op-amp input-stage current ``imax tanh(u / vlin)`` and its derivative.

    Parameters
    ----------
    u
        Differential input voltage ``v+ - v-`` (V).
    imax
        Largest stage current (A): ``SR Cp``, which sets the slew rate.
    vlin
        Input voltage of the linear range (V); the small-signal
        transconductance is ``imax / vlin`` (S).

    Returns
    -------
    (i, di/du)
        Current (A) and transconductance (S).

    Examples
    --------
    >>> drive_current(0.0, 1e-3, 0.1)
    (0.0, 0.01)
    """
    t = math.tanh(u / vlin)
    return imax * t, imax / vlin * (1.0 - t * t)


def clamp_current(u: float, vmax: float, vmin: float, gc: float):
    """Output-swing clamp current and its derivative.

    ``gc (u - vmax)`` above ``vmax``, ``gc (u - vmin)`` below ``vmin``, zero
    in between.

    Parameters
    ----------
    u
        Op-amp output voltage (V).
    vmax, vmin
        Output swing limits (V), ``vmin < vmax``.
    gc
        Clamp conductance (S) outside the limits.

    Returns
    -------
    (i, di/du)
        Current (A) and conductance (S).

    Examples
    --------
    >>> clamp_current(14.0, 13.5, -13.5, 2.0), clamp_current(0.0, 13.5, -13.5, 2.0)
    ((1.0, 2.0), (0.0, 0.0))
    """
    if u > vmax:
        return gc * (u - vmax), gc
    if u < vmin:
        return gc * (u - vmin), gc
    return 0.0, 0.0


def evaluate(u, p, c, g, q, cq):
    """Input-stage and clamp currents (outputs 0, 1) of controls ``vd``, ``V(out)``; no charge.

    Parameters
    ----------
    u
        ``[vd, V(out)]`` (V).
    p
        Parameter row (:data:`PARAMETER_NAMES`).
    c, g, q, cq
        Written: currents (A), ``dc/du`` (diagonal, S), zero charges and capacitances.
    """
    i, gm = drive_current(u[0], p[0], p[1])
    ic, gc = clamp_current(u[1], p[2], p[3], p[4])
    c[0] = i
    c[1] = ic
    g[0, 0] = gm
    g[0, 1] = 0.0
    g[1, 0] = 0.0
    g[1, 1] = gc
    for k in range(2):
        q[k] = 0.0
        cq[k, 0] = 0.0
        cq[k, 1] = 0.0


def limit(u_new, u_old, p, out):
    """No limiting: the tanh and the clamp are bounded in slope; False (device contract: docs/devices.md).

    Parameters
    ----------
    u_new, u_old, p, out
        Proposed and previous controls (V), parameter row, ``u_new`` copied (written).

    Examples
    --------
    >>> out = np.zeros(2)
    >>> limit(np.array([1e-3, 12.0]), np.zeros(2), np.zeros(len(PARAMETER_NAMES)), out), out.tolist()
    (False, [0.001, 12.0])
    """
    out[0] = u_new[0]
    out[1] = u_new[1]
    return False


def series_resistances(p) -> tuple[tuple[str, str, float], ...]:
    """None: the op-amp has no internal node (device contract: docs/devices.md).

    Parameters
    ----------
    p
        Parameter row.

    Examples
    --------
    >>> series_resistances(np.zeros(len(PARAMETER_NAMES)))
    ()
    """
    return ()


def parameters(model: Mapping[str, float], instance: Mapping[str, float], temperature: float,
               nominal: float) -> np.ndarray:
    """The row ``imax, vlin, vmax, vmin, gc, a0, cp`` (docs/devices.md, "Op-amp").

    Parameters
    ----------
    model
        Unused (the op-amp has no ``.model`` card).
    instance
        ``a0``, ``gbw`` (Hz), ``sr`` (V/s), ``vomax``, ``vomin`` (V).
    temperature, nominal
        Unused.

    Raises
    ------
    NetlistError
        Unless A0, GBW, SR > 0 and VOMAX > VOMIN.

    Examples
    --------
    >>> row = parameters({}, {"a0": 2e5, "gbw": 3e6, "sr": 13e6, "vomax": 13.5, "vomin": -13.5}, 27.0, 27.0)
    >>> round(float(row[0]), 4), float(row[2]), float(row[5])  # Imax = SR / (2 pi GBW) (A)
    (0.6897, 13.5, 200000.0)
    """
    a0, gbw, slew = instance["a0"], instance["gbw"], instance["sr"]
    vomax, vomin = instance["vomax"], instance["vomin"]
    if not (a0 > 0 and gbw > 0 and slew > 0 and vomax > vomin):
        raise NetlistError("op-amp needs A0, GBW, SR > 0 and VOMAX > VOMIN")
    capacitance = 1.0 / (2 * math.pi * gbw)
    imax = slew * capacitance
    return np.array([imax, imax, vomax, vomin, CLAMP_FACTOR * imax, a0, capacitance], dtype=float)


def small_signal(g, cq, p) -> dict[str, float]:
    """Effective ``a0`` and ``gbw`` of the single-pole linearization at the operating point.

    ``(1 + A0 gc) V + s A0 Cp V = A0 gm vd`` gives ``a0' = A0 gm / (1 + A0 gc)``
    and ``gbw' = gm / (2 pi Cp)``: A0 and GBW in the linear region; with the
    output clipped the gain collapses, as in ngspice.

    Parameters
    ----------
    g, cq
        Jacobian blocks (2 x 2) at the operating point.
    p
        Parameter row.

    Returns
    -------
    dict
        ``a0`` and ``gbw`` (Hz).

    Examples
    --------
    >>> row = parameters({}, {"a0": 2e5, "gbw": 3e6, "sr": 13e6, "vomax": 13.5, "vomin": -13.5}, 27.0, 27.0)
    >>> g = np.diag([row[0] / row[1], 0.0])
    >>> values = small_signal(g, np.zeros((2, 2)), row)
    >>> round(values["a0"]), round(values["gbw"])
    (200000, 3000000)
    """
    gm, gc = float(g[0, 0]), float(g[1, 1])
    a0, capacitance = p[5], p[6]
    effective_a0 = a0 * gm / (1.0 + a0 * gc)
    effective_gbw = gm / (2 * math.pi * capacitance)
    if effective_a0 <= 0 or effective_gbw <= 0:  # saturated input stage: keep a tiny gain
        effective_a0 = max(effective_a0, 1e-12)
        effective_gbw = max(effective_gbw, 1e-12)
    return {"a0": float(effective_a0), "gbw": float(effective_gbw)}


def noise(u, p, c, g) -> list:
    """None here: the op-amp's input noise is a property of the part (analysis/noise.py); ``[]``.

    Parameters
    ----------
    u, p, c, g
        Operating point (unused; device contract: docs/devices.md).

    Examples
    --------
    >>> noise(np.zeros(2), np.zeros(len(PARAMETER_NAMES)), np.zeros(2), np.zeros((2, 2)))
    []
    """
    return []


def instance(element: Any, values: Mapping[str, float], nodes: tuple[int, ...], context: Any):
    """The host's view of one op-amp: None unless it is a non-ideal ``limited`` op-amp.

    Parameters
    ----------
    element, values
        The flat element (``element.element.level``, ``element.path``) and its numeric values
        (``a0``, ``gbw``, ``sr``, ``vomax``, ``vomin``, ``ideal``).
    nodes, context
        Unknown indices of ``inp``, ``inn``, ``out`` (``-1`` ground); the host's ``DeviceContext`` (``branches``).

    Returns
    -------
    circuitlab.devices.DeviceInstance or None
    """
    from circuitlab.devices.instance import DeviceInstance

    if element.element.level != "limited" or values.get("ideal"):
        return None
    row = parameters({}, values, context.temperature, context.nominal)
    inp, inn, out = nodes
    k = context.branches[0]
    a0 = row[5]
    capacitance = row[6]
    return DeviceInstance(
        element=element.path, kind="opamp", parameters=row,
        controls=((inp, inn), (out, -1)), injections=({k: a0}, {k: -a0}),
        stamps=(("G", out, k, 1.0), ("G", k, out, 1.0), ("C", k, out, a0 * capacitance)),
        labels=(f"op-amp {element.path} input stage", f"op-amp {element.path} output swing"))
