"""``anti-alias``: attenuation at the Nyquist frequency of the sampling rate.

For a sampled node reached linearly from the input (the accelerometer's RC),
the attenuation is the largest gain in the band of interest minus the gain
at ``fs/2``: a first-order 497 Hz low-pass gives only about 7 dB at 1 kHz.
When the ADC samples an envelope behind a rectifier, the filter acting on
the rectified signal is the envelope network itself: its impedance seen by
the diode current, ``|Z(0)/Z(fs/2)|``.
"""

from __future__ import annotations

import numpy as np

from circuitlab.checks.context import CheckContext, db, format_hz
from circuitlab.checks.finding import Finding
from circuitlab.netlist import registry

ID = "anti-alias"


def applies(context: CheckContext) -> str | None:
    """Why ``anti-alias`` cannot run (needs [spec] sampling_rate_hz and an AC input), or ``None``.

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


def _sampled_nodes(context: CheckContext) -> list[tuple[str, str | None, str | None]]:
    """(sampled node, envelope node, input source) of every channel, by role; the design's own when flat."""
    io = context.io
    found = [(c.sampled, c.envelope, c.input or io.input) for c in context.channels if c.sampled]
    return found or [(io.sampled_node, io.envelope, io.input)]


def _envelope_mode(context: CheckContext, node: str, envelope: str | None) -> bool:
    return bool(envelope and node == envelope and context.rectifiers)


def check(context: CheckContext) -> list[Finding]:
    """Attenuation from the band of interest to ``fs/2`` at each sampled node (or of the envelope network).

    A hierarchical design is checked per channel, each sampled node found by its ``[io]`` role and
    excited by the channel's own source.

    Parameters
    ----------
    context : CheckContext
        The design's check context; limits from ``[checks.anti-alias]``.

    Returns
    -------
    list of Finding
        One per sampled node: fail when the attenuation is below ``min_attenuation_db``.

    Examples
    --------
    >>> from circuitlab.design import load_design
    >>> [f.severity for f in check(CheckContext(load_design("designs/accelerometer_rc")))]
    ['fail']
    """
    return [_check_node(context, node, envelope, source) for node, envelope, source in _sampled_nodes(context)]


def _check_node(context: CheckContext, node: str, envelope: str | None, source: str | None) -> Finding:
    minimum = context.design.check_options(ID)["min_attenuation_db"]
    fs = context.spec.sampling_rate_hz
    nyquist = fs / 2
    details: dict = {"nyquist_hz": nyquist, "node": node}
    if _envelope_mode(context, node, envelope):
        impedance = context.impedance(node, [0.0, nyquist])
        attenuation = float(db(impedance[0]) - db(impedance[1]))
        elements = context.elements_at(node)
        text = (f"The envelope network at V({node}) ({', '.join(elements)}) attenuates the rectified signal by "
                f"{attenuation:.1f} dB at the {format_hz(nyquist)} Nyquist frequency of {format_hz(fs)} sampling.")
    else:
        band = context.spec.band_hz
        grid_low, grid_high = (band if band is not None else (1.0, nyquist))
        from circuitlab.analysis.ac import frequency_grid

        grid_low = max(grid_low, 1e-3)  # frequency_grid is logarithmic: a band from 0 Hz starts at 1 mHz
        # the pass band below Nyquist; a band lying wholly above Nyquist is its own reference
        grid_high = min(grid_high, nyquist) if min(grid_high, nyquist) > grid_low else max(grid_high, 2 * grid_low)
        grid = frequency_grid(grid_low, grid_high, 50)
        reference = float(np.max(db(context.response(node, grid, source=source))))
        at_nyquist = float(db(context.response(node, [nyquist], source=source)[0]))
        attenuation = reference - at_nyquist
        channel = context.channel_of(node) if context.channels else None
        elements = tuple(f.path for f in context.flat.elements if registry.is_a(f.element, registry.RESISTOR, registry.CAPACITOR)
                         and (channel is None or channel.owns(f.path)))
        details["passband_gain_db"] = reference
        text = (f"V({node}) is only {attenuation:.1f} dB below its pass-band gain at the {format_hz(nyquist)} "
                f"Nyquist frequency of {format_hz(fs)} sampling, so content there aliases into the band "
                f"almost unattenuated." if attenuation < minimum else
                f"V({node}) is {attenuation:.1f} dB below its pass-band gain at the {format_hz(nyquist)} "
                f"Nyquist frequency of {format_hz(fs)} sampling.")
        if band is not None and fs - band[1] > nyquist:
            fold = fs - band[1]
            details["attenuation_at_fold_of_band_edge_db"] = float(
                reference - db(context.response(node, [fold], source=source)[0]))
            details["fold_frequency_hz"] = fold
    severity = "fail" if attenuation < minimum else "pass"
    return Finding(ID, severity, attenuation, minimum, "dB", text, elements,
                   margin=attenuation / minimum - 1 if minimum > 0 else None,
                   suggestion=None if severity == "pass" else
                   "raise the sampling rate or add filter order (e.g. a 2nd-order Sallen-Key low-pass before the ADC)",
                   details=details)
