"""``nyquist``: filter corners at or above the Nyquist frequency of the sampling rate.

Corners are the poles of V(output)/V(input) with ideal op-amps (the passive
network's natural frequencies, one per complex pair); the elements involved
are those whose value moves the corner (|d ln f / d ln x| > 0.1).  A corner
at or above ``fs/2`` fails when the ADC samples that node directly; when it
samples an envelope behind a rectifier the analog stage still works, but it
has no faithful discrete-time equivalent at ``fs`` (warning).  Corners
above ``near_fraction·fs/2`` are reported as info with their Tustin image
``(fs/π)·atan(π f/fs)`` (where a bilinear equivalent without prewarping
would put them).
"""

from __future__ import annotations

import math

from circuitlab.checks.context import CheckContext, format_hz
from circuitlab.checks.finding import Finding
from circuitlab.netlist import registry

ID = "nyquist"


def applies(context: CheckContext) -> str | None:
    """Why ``nyquist`` cannot run (needs [spec] sampling_rate_hz and an AC input), or ``None``.

    Parameters
    ----------
    context : CheckContext
        The design's check context.

    Examples
    --------
    >>> from circuitlab.design import load_design
    >>> applies(CheckContext(load_design("designs/fsr_force_channel")))
    'no [spec] sampling_rate_hz'
    """
    if context.spec.sampling_rate_hz is None:
        return "no [spec] sampling_rate_hz"
    if not context.has_ac_input:
        return "the design has no AC input ([io] input)"
    return None


def _poles(design, node):
    from circuitlab.design.spec import poles_hz

    return poles_hz(design, node, ideal_opamps=True)


def _involved(design, node: str, poles, channel=None) -> list[tuple[str, ...]]:
    involved: list[list[str]] = [[] for _ in poles]
    flat_circuit = design.linear_circuit().flatten(check=False)
    for name, value in design.element_values.items():
        flat = flat_circuit.element(name)
        # inside subcircuits only the reference channel's own parts (X1.R1), not library internals
        if not registry.is_passive(flat.element) or ("." in name and (channel is None or not channel.owns(name))):
            continue
        try:
            moved = _poles(design.with_values({name: float(value) * 1.01}), node)
        except Exception:  # noqa: BLE001 - a perturbation that breaks the circuit moves nothing useful
            continue
        for index, (frequency, _zeta, is_complex) in enumerate(poles):
            same = [p for p in moved if p[2] == is_complex]
            if not same:
                continue
            nearest = min(same, key=lambda p: abs(math.log(p[0] / frequency)))
            # log-sensitivity d ln f / d ln x of the corner, from the 1 % step above
            sensitivity = math.log(nearest[0] / frequency) / math.log(1.01)
            if abs(sensitivity) > 0.1:
                involved[index].append(name)
    return [tuple(names) for names in involved]


def _attenuation_at_nyquist(context: CheckContext, node: str, nyquist: float) -> float:
    """Pass-band gain (largest over the band of interest below Nyquist) minus the gain at ``fs/2``, in dB."""
    import numpy as np

    from circuitlab.analysis.ac import frequency_grid
    from circuitlab.checks.context import db

    band = context.spec.band_hz
    low, high = band if band is not None else (1.0, nyquist)
    high = min(high, nyquist) if high > low else high
    # frequency_grid is logarithmic: a band from 0 Hz starts at 1 mHz, and a band clipped to
    # nothing by Nyquist still spans an octave
    grid = frequency_grid(max(low, 1e-3), max(high, 2 * max(low, 1e-3)), 50)
    reference = float(np.max(db(context.response(node, grid))))
    return reference - float(db(context.response(node, [nyquist])[0]))


def check(context: CheckContext) -> list[Finding]:
    """Filter corners (poles with ideal op-amps) at or near the Nyquist frequency ``fs/2``.

    Parameters
    ----------
    context
        The design's :class:`~circuitlab.checks.context.CheckContext`; the
        limits come from ``[checks.nyquist]`` (defaults in
        :data:`circuitlab.design.CHECK_OPTIONS`).

    Returns
    -------
    list of Finding
        One finding per corner: fail at or above ``fs/2`` on a directly sampled node (warning behind
        a rectifier), info above ``near_fraction·fs/2``, else pass.
    """
    near = context.design.check_options(ID)["near_fraction"]
    fs = context.spec.sampling_rate_hz
    nyquist = fs / 2
    node = context.io.output
    direct = context.io.sampled_node == node or not context.rectifiers
    design, channel = context.design, None
    if context.channels:
        # a hierarchical design: the corners of the reference channel, on that channel alone
        from circuitlab.design.channels import channel_design

        channel = context.channel_of(node)
        if channel is not None:
            design = channel_design(design, channel)
    poles = _poles(design, node)
    involved = _involved(design, node, poles, channel)
    findings = []
    for (frequency, zeta, is_complex), elements in zip(poles, involved):
        kind = f"complex pole pair (ζ = {zeta:.3f})" if is_complex else "real pole"
        details = {"corner_hz": frequency, "zeta": zeta if is_complex else None, "nyquist_hz": nyquist,
                   "ratio_to_nyquist": frequency / nyquist}
        attenuation = None
        if direct and frequency >= near * nyquist:
            attenuation = _attenuation_at_nyquist(context, node, nyquist)
            details["attenuation_at_nyquist_db"] = attenuation
        if frequency >= nyquist and direct:
            severity = "fail"
            minimum = context.design.check_options("anti-alias")["min_attenuation_db"]
            text = (f"The {format_hz(frequency)} {kind} of V({node}) lies at or above the {format_hz(nyquist)} "
                    f"Nyquist frequency of {format_hz(fs)} sampling: as the anti-alias filter of the sampled "
                    f"node it leaves V({node}) only {attenuation:.1f} dB below its pass-band gain at Nyquist, so "
                    "content between Nyquist and the corner folds back into the band.")
            suggestion = (f"lower the corner below {format_hz(nyquist)} (larger R or C) or add filter order until "
                          f"V({node}) is at least {minimum:g} dB down at Nyquist, or raise the sampling rate")
        elif frequency >= nyquist:
            severity = "warning"
            text = (f"The {format_hz(frequency)} {kind} of V({node}) lies at or above the {format_hz(nyquist)} "
                    f"Nyquist frequency of {format_hz(fs)} sampling: the stage has no faithful discrete-time "
                    f"equivalent at {format_hz(fs)}, simulate it at a high internal rate and sample the envelope.")
            suggestion = "simulate the analog stage at tens of kHz and decimate, or raise the sampling rate"
        elif frequency >= near * nyquist and direct:
            severity = "info"
            text = (f"The {format_hz(frequency)} {kind} of V({node}) is {frequency / nyquist:.0%} of Nyquist: as "
                    f"the anti-alias filter of the sampled node it leaves V({node}) {attenuation:.1f} dB below its "
                    "pass-band gain at Nyquist (the anti-alias check judges that attenuation).")
            suggestion = None
        elif frequency >= near * nyquist:
            severity = "info"
            tustin = fs / math.pi * math.atan(math.pi * frequency / fs)
            details["tustin_image_hz"] = tustin
            text = (f"The {format_hz(frequency)} {kind} of V({node}) is {frequency / nyquist:.0%} of Nyquist: "
                    f"a bilinear equivalent without prewarping would put it at {format_hz(tustin)}.")
            suggestion = "prewarp at this corner (or simulate at a higher rate) when discretizing"
        else:
            severity = "pass"
            text = f"The {format_hz(frequency)} {kind} of V({node}) is well below the {format_hz(nyquist)} Nyquist frequency."
            suggestion = None
        findings.append(Finding(ID, severity, frequency, nyquist, "Hz", text, elements,
                                margin=1 - frequency / nyquist, suggestion=suggestion, details=details))
    return findings
