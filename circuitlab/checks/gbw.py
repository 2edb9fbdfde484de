"""``gbw``: closed-loop bandwidth GBW/noise-gain of every op-amp stage vs the band of interest.

The noise gain of a stage is computed from the circuit: the gain from a
voltage source in series with the op-amp's + input to its output, with the
feedback network around ideal op-amps (it is ``1 + R5/R4`` = 67.7 for the
slip stage's amplifier and 1 for a follower).  A single-pole op-amp then
closes its loop at ``GBW/NG`` (≈ 44 kHz for the slip stage) and loses
``20·log10|1 + NG/A(jf)|`` of gain at the band edge.  A second finding
compares the whole chain with real and ideal op-amps at the band edge.
"""

from __future__ import annotations

import numpy as np

from circuitlab.checks.context import CheckContext, db, format_hz
from circuitlab.checks.finding import Finding

ID = "gbw"


def applies(context: CheckContext) -> str | None:
    """Why ``gbw`` cannot run (needs an op-amp and [spec] band_hz), or ``None``.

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
    if context.spec.band_hz is None:
        return "no [spec] band_hz (band of interest)"
    return None


def check(context: CheckContext) -> list[Finding]:
    """Closed-loop bandwidth ``GBW/noise gain`` of every op-amp stage vs the band edge.

    Parameters
    ----------
    context
        The design's :class:`~circuitlab.checks.context.CheckContext`; the
        limits come from ``[checks.gbw]`` (defaults in
        :data:`circuitlab.design.CHECK_OPTIONS`).

    Returns
    -------
    list of Finding
        One finding per op-amp (fail when the loop closes below the band edge, warning when
        the gain error there exceeds ``max_gain_error_db``; info for ideal op-amps), and one comparing
        the output with real and ideal op-amps at the band edge.
    """
    options = context.design.check_options(ID)
    max_error = options["max_gain_error_db"]
    f_high = context.spec.band_hz[1]
    findings = []
    for opamp in context.opamps:
        if opamp.level == "ideal" or "gbw" not in opamp.values:
            findings.append(Finding(ID, "info", None, None, "Hz",
                                    f"{opamp.path} is an ideal op-amp: it has no gain-bandwidth limit to check.",
                                    (opamp.path,)))
            continue
        gbw, a0 = opamp.values["gbw"], opamp.values["a0"]
        noise_gain = context.noise_gain(opamp.path)
        magnitude = float(np.max(np.abs(noise_gain)))
        f_closed = gbw / magnitude
        gain_at_edge = context.noise_gain(opamp.path, [f_high])[0]
        open_loop = a0 / (1 + 1j * f_high * a0 / gbw)
        error_db = float(-db(1 + gain_at_edge / open_loop))
        if f_closed <= f_high:
            severity = "fail"
        elif abs(error_db) > max_error:
            severity = "warning"
        else:
            severity = "pass"
        findings.append(Finding(
            ID, severity, f_closed, f_high, "Hz",
            f"{opamp.path} ({opamp.model}) runs at a noise gain of {magnitude:.4g}, so its loop closes at "
            f"GBW/NG = {format_hz(f_closed)} against the {format_hz(f_high)} band edge, where it loses "
            f"{abs(error_db):.2f} dB of gain." + opamp.figures_note,
            (opamp.path,), margin=1 - f_high / f_closed,
            suggestion=None if severity == "pass" else
            "lower this stage's gain (split it over two stages) or use an op-amp with a larger GBW",
            details={"noise_gain": magnitude, "gbw_hz": gbw, "closed_loop_bandwidth_hz": f_closed,
                     "gain_error_db_at_band_edge": error_db, "max_gain_error_db": max_error},
        ))
    if context.has_ac_input and any(o.level != "ideal" for o in context.opamps):
        node = context.io.output
        real = context.response(node, [f_high])[0]
        ideal = context.response(node, [f_high], ideal=True)[0]
        if abs(ideal) > 0:
            error_db = float(db(real) - db(ideal))
            severity = "warning" if abs(error_db) > max_error else "pass"
            findings.append(Finding(
                ID, severity, error_db, -max_error, "dB",
                f"At the {format_hz(f_high)} band edge V({node}) is {abs(error_db):.2f} dB "
                f"{'below' if error_db < 0 else 'above'} the ideal-op-amp response "
                f"({float(db(real)):.3f} dB vs {float(db(ideal)):.3f} dB).",
                tuple(o.path for o in context.opamps), margin=1 - abs(error_db) / max_error,
                details={"node": node, "gain_db": float(db(real)), "ideal_gain_db": float(db(ideal))},
            ))
    return findings
