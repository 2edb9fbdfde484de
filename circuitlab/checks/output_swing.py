"""``output-swing``: headroom of every op-amp output to its swing limits (VOMAX/VOMIN).

The excursion is the DC operating point (over the DC sweep for a DC design) plus the peak AC
signal over the band; a library part's swing is the design's rails minus its output headroom
(:mod:`circuitlab.models.opamp_parts`), netlist VOMAX/VOMIN are absolute.  A precision
rectifier's op-amp is measured on a short transient instead (docs/designs.md, "Design-rule checks").
"""

from __future__ import annotations

import numpy as np

from circuitlab.checks.context import CheckContext, format_v
from circuitlab.checks.finding import Finding
from circuitlab.netlist import registry

ID = "output-swing"
SATURATING_RECTIFIER = (
    "add a feedback diode from the op-amp's inverting input to its output and take the rectifier's feedback "
    "through a resistor, so the op-amp does not saturate while its diode is off (designs/slip_stage_precision)"
)


def applies(context: CheckContext) -> str | None:
    """Why ``output-swing`` cannot run (needs an op-amp model with an output swing limit), or ``None``.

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
    swings = _transient_swings(context) if ac else {}
    findings = []
    for opamp in context.opamps:
        swing = opamp.swing
        if swing is None:
            continue
        low_limit, high_limit = swing
        dc = context.dc_voltages(opamp.out)
        peak = context.peak_amplitude(opamp.out) if ac else 0.0
        upper, lower = float(np.max(dc)) + peak, float(np.min(dc)) - peak
        transient = swings.get(opamp.path) if ac else None
        if transient is not None:
            lower, upper, frequency = transient
        headroom = min(high_limit - upper, lower - low_limit)
        if headroom < 0:
            severity = "fail"
        elif headroom < minimum:
            severity = "warning"
        else:
            severity = "pass"
        details = {"dc_min_v": float(np.min(dc)), "dc_max_v": float(np.max(dc)), "ac_peak_v": peak,
                   "vomin_v": low_limit, "vomax_v": high_limit}
        if transient is not None:
            details.update({"transient_min_v": lower, "transient_max_v": upper, "transient_frequency_hz": frequency,
                            "linear_min_v": float(np.min(dc)) - peak, "linear_max_v": float(np.max(dc)) + peak})
        how = (f" (transient at the expected {format_v(context.spec.input_amplitude_v)}, {frequency:.4g} Hz input: "
               f"diodes in its feedback loop; the linear view says ±{format_v(peak)})" if transient is not None else
               f" (DC plus a {format_v(peak)} peak)" if ac else " over the DC sweep")
        text = (f"{opamp.path} swings from {format_v(lower)} to {format_v(upper)}" + how
                + (f" inside its {format_v(low_limit)} .. {format_v(high_limit)} output range, "
                   f"leaving {format_v(headroom)} of headroom." if headroom >= 0 else
                   f", beyond its {format_v(low_limit)} .. {format_v(high_limit)} output range by "
                   f"{format_v(-headroom)}: the output clips."))
        if ac and peak > 0 and transient is None:
            gain = peak / context.spec.input_amplitude_v
            clip = (min(high_limit - float(np.max(dc)), float(np.min(dc)) - low_limit)) / gain
            details["max_input_amplitude_v"] = clip
        findings.append(Finding(ID, severity, headroom, minimum, "V", text + opamp.figures_note, (opamp.path,),
                                margin=headroom / (0.5 * (high_limit - low_limit)),
                                suggestion=None if severity == "pass" else SATURATING_RECTIFIER
                                if transient is not None else
                                "reduce the gain or the input level, or raise the rails",
                                details=details))
    return findings


def _sine_frequency(context: CheckContext) -> float:
    """The input source's SIN frequency if it has one, else the geometric centre of the band."""
    source = context.design.circuit.element(context.design.io.input)
    waveform = getattr(source, "waveform", None)
    if waveform is not None and waveform.function.upper() == "SIN" and len(waveform.arguments) >= 3:
        try:
            frequency = float(waveform.arguments[2].evaluate(context.design.param_values))
        except Exception:  # noqa: BLE001 - an unusual expression: fall back to the band
            frequency = 0.0
        if frequency > 0:
            return frequency
    low, high = context.spec.band_hz
    return float(np.sqrt(max(low, high / 100.0) * high))


def _transient_swings(context: CheckContext) -> dict[str, tuple[float, float, float]]:
    """Output range (min, max, frequency) of each op-amp with a diode in its loop, from a transient."""

    design = context.design
    circuit = design.circuit
    hosts = set(design.precision_rectifiers().values())
    opamps = {e.name: e for e in circuit.elements if e.name in hosts}
    for element in circuit.elements:  # a diode straight across an op-amp's output and inverting input
        if registry.is_diode(element):
            ends = {n.lower() for n in element.nodes}
            for other in circuit.elements:
                if registry.is_opamp(other) and ends == {other.nodes[1].lower(), other.nodes[2].lower()}:
                    opamps[other.name] = other
    if not opamps or design.io.input is None:
        return {}
    from circuitlab.analysis.tran import transient

    frequency = _sine_frequency(context)
    period = 1.0 / frequency
    stop = 30 * period
    times = np.linspace(0.0, stop, 30 * 64 + 1)
    values = context.spec.input_amplitude_v * np.sin(2 * np.pi * frequency * times)
    nodes = [o.nodes[2] for o in opamps.values()]
    try:
        result = transient(circuit, stop=stop, step=period / 100, nodes=nodes,
                           waveforms={design.io.input: (times, values)})
    except Exception:  # noqa: BLE001 - keep the linear estimate if the transient cannot run
        return {}
    keep = np.asarray(result.time) >= stop - 10 * period
    swings = {}
    for name, opamp in opamps.items():
        v = np.asarray(result.voltage(opamp.nodes[2]))[keep]
        swings[name] = (float(v.min()), float(v.max()), frequency)
    return swings

