"""``output-swing``: headroom of every op-amp output to its swing limits (VOMAX/VOMIN).

The expected excursion is the DC operating point (over the DC sweep for a
DC design) plus the peak AC signal over the band for the expected input
amplitude.  The library's swing figures are specified at ±15 V; for other
rails the same distance to each rail is assumed.
"""

from __future__ import annotations

import numpy as np

from circuitlab.checks.context import CheckContext, format_v
from circuitlab.checks.finding import Finding

ID = "output-swing"


def applies(context: CheckContext) -> str | None:
    """Why the ``output-swing`` check cannot run on this design, or ``None`` when it can.

    Parameters
    ----------
    context
        The design's :class:`~circuitlab.checks.context.CheckContext`.

    Returns
    -------
    str or None
        The reason to skip (it needs an op-amp model with an output swing limit), or ``None``.
    """
    if not context.opamps:
        return "the design has no op-amps"
    if not any(o.swing for o in context.opamps):
        return "no op-amp model with an output swing limit"
    return None


def check(context: CheckContext) -> list[Finding]:
    """Headroom of every op-amp output (DC plus peak AC) to its swing limits.

    Parameters
    ----------
    context
        The design's :class:`~circuitlab.checks.context.CheckContext`; the
        limits come from ``[checks.output-swing]`` (defaults in
        :data:`circuitlab.design.CHECK_OPTIONS`).

    Returns
    -------
    list of Finding
        One finding per op-amp: fail beyond a limit, warning within ``min_headroom_v`` of it.
    """
    minimum = context.design.check_options(ID)["min_headroom_v"]
    ac = context.has_ac_input and context.spec.input_amplitude_v is not None and context.spec.band_hz is not None
    findings = []
    for opamp in context.opamps:
        swing = opamp.swing
        if swing is None:
            continue
        low_limit, high_limit = swing
        dc = context.dc_voltages(opamp.out)
        peak = context.peak_amplitude(opamp.out) if ac else 0.0
        upper, lower = float(np.max(dc)) + peak, float(np.min(dc)) - peak
        headroom = min(high_limit - upper, lower - low_limit)
        if headroom < 0:
            severity = "fail"
        elif headroom < minimum:
            severity = "warning"
        else:
            severity = "pass"
        details = {"dc_min_v": float(np.min(dc)), "dc_max_v": float(np.max(dc)), "ac_peak_v": peak,
                   "vomin_v": low_limit, "vomax_v": high_limit}
        text = (f"{opamp.path} swings from {format_v(lower)} to {format_v(upper)}"
                + (f" (DC plus a {format_v(peak)} peak)" if ac else " over the DC sweep")
                + (f" inside its {format_v(low_limit)} .. {format_v(high_limit)} output range, "
                   f"leaving {format_v(headroom)} of headroom." if headroom >= 0 else
                   f", beyond its {format_v(low_limit)} .. {format_v(high_limit)} output range by "
                   f"{format_v(-headroom)}: the output clips."))
        if ac and peak > 0:
            gain = peak / context.spec.input_amplitude_v
            clip = (min(high_limit - float(np.max(dc)), float(np.min(dc)) - low_limit)) / gain
            details["max_input_amplitude_v"] = clip
        findings.append(Finding(ID, severity, headroom, minimum, "V", text, (opamp.path,),
                                margin=headroom / (0.5 * (high_limit - low_limit)),
                                suggestion=None if severity == "pass" else
                                "reduce the gain or the input level, or raise the rails",
                                details=details))
    return findings
