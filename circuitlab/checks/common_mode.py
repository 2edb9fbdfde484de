"""``common-mode``: op-amp input voltages vs the input common-mode range (VCMMIN/VCMMAX).

The TL07x input range reaches its positive rail but not its negative one
(about −11.5 V at ±15 V; near the negative rail the output phase-reverses).
Each input's excursion is its DC voltage (over the DC sweep for a DC design)
plus the peak AC signal at that node.  The range of a part of the op-amp
library is the design's rails minus the part's input headroom (negative for
rail-to-rail inputs, which reach past the rails; see
:mod:`circuitlab.models.opamp_parts`).
"""

from __future__ import annotations

import numpy as np

from circuitlab.checks.context import CheckContext, format_v
from circuitlab.checks.finding import Finding

ID = "common-mode"


def applies(context: CheckContext) -> str | None:
    """Why ``common-mode`` cannot run (needs an op-amp model with a common-mode range), or ``None``.

    Parameters
    ----------
    context : CheckContext
        The design's check context.

    Examples
    --------
    >>> from circuitlab.design import load_design
    >>> applies(CheckContext(load_design("designs/accelerometer_rc")))
    'the design has no op-amps'
    """
    if not context.opamps:
        return "the design has no op-amps"
    if not any(o.common_mode for o in context.opamps):
        return "no op-amp model with a common-mode range"
    return None


def check(context: CheckContext) -> list[Finding]:
    """Margin of every op-amp input (DC plus peak AC) to the input common-mode range.

    Parameters
    ----------
    context
        The design's :class:`~circuitlab.checks.context.CheckContext`; the
        limits come from ``[checks.common-mode]`` (defaults in
        :data:`circuitlab.design.CHECK_OPTIONS`).

    Returns
    -------
    list of Finding
        One finding per op-amp: fail outside the range, warning within ``min_margin_v`` of it.
    """
    minimum = context.design.check_options(ID)["min_margin_v"]
    ac = context.has_ac_input and context.spec.input_amplitude_v is not None and context.spec.band_hz is not None
    findings = []
    for opamp in context.opamps:
        limits = opamp.common_mode
        if limits is None:
            continue
        low_limit, high_limit = limits
        uppers, lowers = [], []
        for node in (opamp.inp, opamp.inn):
            dc = context.dc_voltages(node) if node != "0" else np.zeros(1)
            peak = context.peak_amplitude(node) if ac and node != "0" else 0.0
            uppers.append(float(np.max(dc)) + peak)
            lowers.append(float(np.min(dc)) - peak)
        upper, lower = max(uppers), min(lowers)
        margin = min(high_limit - upper, lower - low_limit)
        severity = "fail" if margin < 0 else "warning" if margin < minimum else "pass"
        where = "inside" if margin >= 0 else "beyond"
        spare = f"{format_v(margin)} to spare" if margin >= 0 else f"exceeded by {format_v(-margin)}"
        findings.append(Finding(
            ID, severity, margin, minimum, "V",
            f"{opamp.path}'s inputs span {format_v(lower)} .. {format_v(upper)} {where} its "
            f"{format_v(low_limit)} .. {format_v(high_limit)} common-mode range "
            f"({spare}; a {opamp.model} input range does not reach its negative rail)."
            if opamp.model.upper().startswith("TL07") and opamp.measured is None else
            f"{opamp.path}'s inputs span {format_v(lower)} .. {format_v(upper)} {where} its "
            f"{format_v(low_limit)} .. {format_v(high_limit)} common-mode range ({spare})." + opamp.figures_note,
            (opamp.path,), margin=margin / (0.5 * (high_limit - low_limit)),
            suggestion=None if severity == "pass" else
            "bias the inputs towards mid-supply or use a rail-to-rail-input op-amp",
            details={"input_low_v": lower, "input_high_v": upper, "vcmmin_v": low_limit, "vcmmax_v": high_limit},
        ))
    return findings
