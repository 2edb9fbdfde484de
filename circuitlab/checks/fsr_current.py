"""``fsr-current``: current density through the FSR at maximum force vs 1 mA/cm² of active area.

The datasheet (thesis Table 3.1) limits the FSR current to 1 mA per cm² of
active area.  The current is computed from the DC operating point of the
circuit over the force range (the FSR resistance falls with force, so the
worst case is the maximum force).
"""

from __future__ import annotations

import numpy as np

from circuitlab.checks.context import CheckContext
from circuitlab.checks.finding import Finding

ID = "fsr-current"


def applies(context: CheckContext) -> str | None:
    """Why ``fsr-current`` cannot run (needs [parts.fsr]), or ``None``.

    Parameters
    ----------
    context : CheckContext
        The design's check context.

    Examples
    --------
    >>> from circuitlab.design import load_design
    >>> applies(CheckContext(load_design("designs/accelerometer_rc")))
    'no [parts.fsr]'
    """
    if context.design.parts.fsr is None:
        return "no [parts.fsr]"
    return None


def _max_force(context: CheckContext) -> float:
    fsr = context.design.parts.fsr
    for candidate in (fsr.max_force_n, (context.spec.force_range_n or (None, None))[1],
                      (context.io.dc_range or (None, None))[1]):
        if candidate is not None:
            return float(candidate)
    return float(context.design.param_values[fsr.force_param])


def check(context: CheckContext) -> list[Finding]:
    """Current density through the FSR at the maximum force of the sweep vs the datasheet limit.

    Parameters
    ----------
    context
        The design's :class:`~circuitlab.checks.context.CheckContext`; the
        limits come from ``[checks.fsr-current]`` (defaults in
        :data:`circuitlab.design.CHECK_OPTIONS`).

    Returns
    -------
    list of Finding
        One finding: fail above the limit (1 mA/cm² of active area by default).
    """
    from circuitlab.analysis.op import operating_point

    limit = context.design.check_options(ID)["limit_ma_per_cm2"]
    fsr = context.design.parts.fsr
    high = _max_force(context)
    low = (context.spec.force_range_n or (high / 100, high))[0]
    forces = np.geomspace(min(low, high), high, 61)
    op = operating_point(context.linear, values={fsr.force_param: forces})
    element = op.flat.element(fsr.element)
    resistance = np.broadcast_to(np.asarray(element.values["value"], dtype=float), forces.shape)
    a, b = element.nodes
    current = np.abs(np.asarray(op.voltage(a)) - np.asarray(op.voltage(b))) / resistance
    density = current * 1e3 / fsr.active_area_cm2
    worst = float(density[-1])
    severity = "fail" if worst > limit else "pass"
    over = np.nonzero(density > limit)[0]
    details = {"max_force_n": high, "fsr_resistance_ohm": float(resistance[-1]), "current_ma": float(current[-1] * 1e3),
               "active_area_cm2": fsr.active_area_cm2, "sensor": fsr.sensor}
    if over.size:
        k = int(over[0])
        if k > 0:
            # log-interpolate the force at which the density crosses the limit
            f0, f1, d0, d1 = forces[k - 1], forces[k], density[k - 1], density[k]
            t = np.log(limit / d0) / np.log(d1 / d0)
            details["limit_crossed_at_n"] = float(np.exp(np.log(f0) + t * np.log(f1 / f0)))
        else:
            details["limit_crossed_at_n"] = float(forces[0])
    text = (f"At {high:g} N the {fsr.sensor} ({fsr.element} = {resistance[-1]:.4g} Ω) carries "
            f"{current[-1] * 1e3:.3g} mA over {fsr.active_area_cm2:.3g} cm², i.e. {worst:.3g} mA/cm² against the "
            f"datasheet's {limit:g} mA/cm²"
            + (f" (exceeded above {details['limit_crossed_at_n']:.2g} N)." if over.size else "."))
    return [Finding(ID, severity, worst, limit, "mA/cm2", text, (fsr.element,), margin=1 - worst / limit,
                    suggestion=None if severity == "pass" else
                    "lower the bridge supply or add series resistance (a larger Rw), or use the larger FSR 402",
                    details=details)]
