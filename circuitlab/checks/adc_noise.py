"""``adc-noise``: the analog noise at the ADC's input against its LSB.

The noise at the node the converter samples (``[io] sampled``), integrated over the band of
interest (``[spec] band_hz``, :func:`circuitlab.design.noise.noise_section`), is compared with
the LSB of ``[adc]`` (``full_scale_v / 2**bits``).  Above ``max_lsb`` LSB rms (½ by default)
the analog noise, not the converter, sets the resolution: the low bits digitize noise (warning).
Below it the finding passes and says which noise dominates, the analog one or the quantization
noise ``LSB/sqrt(12)`` (0.29 LSB rms).
"""

from __future__ import annotations

from circuitlab.checks.context import CheckContext
from circuitlab.checks.finding import Finding

ID = "adc-noise"


def applies(context: CheckContext) -> str | None:
    """Why the ``adc-noise`` check cannot run on this design, or ``None`` when it can.

    Parameters
    ----------
    context : CheckContext
        The design's check context.

    Returns
    -------
    str or None
        The reason to skip (it needs ``[adc]`` and ``[spec] band_hz``), or ``None``.

    Examples
    --------
    >>> from circuitlab.design import load_design
    >>> applies(CheckContext(load_design("designs/accelerometer_rc")))
    'no [adc] (bits, full_scale_v)'
    """
    if context.design.adc is None:
        return "no [adc] (bits, full_scale_v)"
    if context.spec.band_hz is None:
        return "no [spec] band_hz to integrate the noise over"
    return None


def check(context: CheckContext) -> list[Finding]:
    """Compare the integrated noise at the sampled node with ``max_lsb`` LSB.

    Parameters
    ----------
    context
        The design's :class:`~circuitlab.checks.context.CheckContext`; the limit comes from
        ``[checks.adc-noise] max_lsb`` (default in :data:`circuitlab.design.CHECK_OPTIONS`).

    Returns
    -------
    list of Finding
        One finding, in LSB rms: a warning above ``max_lsb``, else pass.
    """
    from circuitlab.design.noise import noise_section

    design = context.design
    limit = design.check_options(ID)["max_lsb"]
    node = context.io.sampled_node
    if context.channels:
        # a hierarchical design: the channel that holds the sampled node, on its own
        from circuitlab.design.channels import channel_design

        channel = context.channel_of(node)
        if channel is not None:
            design = channel_design(design, channel)
    section = noise_section(design, top=3)
    adc = section.adc
    measured = section.lsb_fraction
    low, high = section.band_hz
    details = {"node": section.adc_node, "noise_rms_v": section.adc_rms_v, "lsb_v": section.adc_lsb_v,
               "quantization_rms_v": section.quantization_rms_v, "dominant": section.dominant,
               "band_hz": [low, high], "bits": adc.bits, "full_scale_v": adc.full_scale_v}
    top = [label for label, _, _ in section.top]
    summary = section.adc_line()
    behind = [note for note in section.notes if "behind the rectifier" in note]
    if behind:  # say so in the finding too: the figure is a small-signal one
        summary += f" ({behind[0]})"
    if measured > limit:
        return [Finding(
            id=ID, severity="warning", measured=measured, limit=limit, unit="LSB",
            explanation=(f"{summary}; above {limit:g} LSB rms over {low:g}-{high:g} Hz the low bits of "
                         "the conversion digitize analog noise"),
            elements=tuple(top), margin=(limit - measured) / limit,
            suggestion=("narrow the band ahead of the ADC, lower the noise of the largest contributors "
                        f"({', '.join(top)}), or use fewer bits (or a larger full scale)"),
            details=details)]
    return [Finding(id=ID, severity="pass", measured=measured, limit=limit, unit="LSB",
                    explanation=f"{summary}; within {limit:g} LSB rms over {low:g}-{high:g} Hz",
                    margin=(limit - measured) / limit, details=details)]
