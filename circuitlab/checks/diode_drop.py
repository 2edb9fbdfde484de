"""``diode-drop``: the expected signal at a rectifier diode vs the diode's forward voltage.

``Vf = N·Vt·ln(1 + I/IS) + I·RS`` from the diode's ``.model`` at the current the envelope load
draws at the signal peak, ``I = Vpeak / R_load`` (``R_load``: DC resistance from the cathode to
ground, R6 for the slip stage).  The fraction ``Vf/Vpeak`` never reaches the envelope; a
precision rectifier divides the drop by the loop gain.  The finding's fields: docs/designs.md,
"Design-rule checks".
"""

from __future__ import annotations

import numpy as np

from circuitlab.checks.context import CheckContext, format_v
from circuitlab.constants import CELSIUS_TO_KELVIN
from circuitlab.models.diodes import DiodeLaw
from circuitlab.checks.finding import Finding

ID = "diode-drop"

PRECISION_RECTIFIER = (
    "use a precision rectifier: drive the diode from a spare TL074 section with the feedback taken "
    "from the cathode (the drop is divided by the loop gain), as in designs/slip_stage_precision"
)


def applies(context: CheckContext) -> str | None:
    """Why ``diode-drop`` cannot run (needs a diode, an AC input, [spec] band_hz and input_amplitude_v), or ``None``.

    Parameters
    ----------
    context : CheckContext
        The design's check context.

    Examples
    --------
    >>> from circuitlab.design import load_design
    >>> applies(CheckContext(load_design("designs/accelerometer_rc")))
    'the design has no diodes'
    """
    if not context.rectifiers:
        return "the design has no diodes"
    if not context.has_ac_input or context.spec.input_amplitude_v is None or context.spec.band_hz is None:
        return "needs an AC input, [spec] band_hz and input_amplitude_v"
    return None


def forward_voltage(current: float, *, saturation_current: float, emission: float, series_resistance: float,
                    temperature_c: float = 27.0) -> float:
    """Diode forward voltage at ``current`` (A): ``Vf = N·Vt·ln(1 + I/IS) + I·RS``, ``Vt = kT/q``.

    Parameters
    ----------
    current
        Forward current, A.
    saturation_current, emission, series_resistance
        ``IS`` (A), ``N`` and ``RS`` (ohm) of the ``.model`` card.
    temperature_c
        Junction temperature, °C (SPICE's default 27 °C).

    Examples
    --------
    A 1N4148 (IS = 2.52 nA, N = 1.752, RS = 0.568 Ω) at 1 mA:

    >>> round(forward_voltage(1e-3, saturation_current=2.52e-9, emission=1.752, series_resistance=0.568), 4)
    0.5847
    """
    law = DiodeLaw(saturation_current=saturation_current, emission_coefficient=emission,
                   series_resistance=series_resistance, temperature=temperature_c + CELSIUS_TO_KELVIN)
    return float(law.voltage(current))


def check(context: CheckContext) -> list[Finding]:
    """Fraction of the peak signal lost in the forward voltage of every rectifier diode.

    Parameters
    ----------
    context
        The design's :class:`~circuitlab.checks.context.CheckContext`; the
        limits come from ``[checks.diode-drop]`` (defaults in
        :data:`circuitlab.design.CHECK_OPTIONS`).

    Returns
    -------
    list of Finding
        One finding per diode: measured is the percentage of the peak lost in the drop, limit
        the threshold it was compared with; fail / warning when the loss reaches ``fail_loss`` /
        ``warn_loss``; a precision rectifier divides the drop by its op-amp's loop gain.
    """
    options = context.design.check_options(ID)
    circuit = context.design.circuit
    amplitude = context.spec.input_amplitude_v
    findings = []
    flat = circuit.flatten(check=False)
    for name, loop in context.rectifiers.items():
        # a diode inside a subcircuit instance is named by its flattened path (X3.D1), on flattened nodes
        flat_diode = flat.element(name)
        diode = flat_diode.element
        model = circuit.model(diode.model)
        parameters = model.parameter_values() if model is not None else {}
        area = float(flat_diode.values.get("area", 1.0)) if diode.area is not None else 1.0
        # SPICE's D defaults (IS = 1e-14 A, N = 1, RS = 0); AREA scales IS up and RS down
        saturation = parameters.get("IS", 1e-14) * area
        emission = parameters.get("N", 1.0)
        series = parameters.get("RS", 0.0) / area
        anode, cathode = flat_diode.nodes
        opamp = next((o for o in context.opamps if o.path == loop), None)
        signal_node = opamp.inp if opamp is not None else anode
        source = context.source_for(name)
        gain = (float(np.max(np.abs(context.response(signal_node, source=source)))) if signal_node != "0"
                else 0.0)
        peak = amplitude * gain
        if peak <= 0:
            continue
        load = float(np.real(context.impedance(cathode, [0.0])[0])) if cathode != "0" else 0.0
        if not load > 0:
            continue

        def vf(signal: float) -> float:
            return forward_voltage(signal / load, saturation_current=saturation, emission=emission,
                                   series_resistance=series, temperature_c=options["temperature_c"])

        drop = vf(peak)
        loop_gain = 1.0
        if opamp is not None:
            # inside the loop the drop is divided by the open-loop gain at the band edge
            f_high = context.spec.band_hz[1]
            if opamp.level == "ideal" or "a0" not in opamp.values:
                loop_gain = float("inf")
            else:
                a0, gbw = opamp.values["a0"], opamp.values["gbw"]
                loop_gain = abs(a0 / (1 + 1j * f_high * a0 / gbw))
            drop = drop / loop_gain
        loss = min(drop / peak, 1.0)
        drop_1ma = forward_voltage(1e-3, saturation_current=saturation, emission=emission,
                                   series_resistance=series, temperature_c=options["temperature_c"])
        # input amplitude at which half of the signal survives (vf(v) = v/2)
        from circuitlab.design.spec import bisect_root

        # log-domain bisection: the signal at which the envelope keeps half of it
        half = 10 ** bisect_root(lambda x: vf(10**x) / loop_gain - 0.5 * 10**x, -9.0, 3.0, xtol=1e-10) / gain
        severity = "fail" if loss >= options["fail_loss"] else "warning" if loss >= options["warn_loss"] else "pass"
        threshold = options["fail_loss"] if severity == "fail" else options["warn_loss"]
        verdict = (f"at or above the {100 * threshold:g} % fail_loss" if severity == "fail" else
                   f"at or above the {100 * threshold:g} % warn_loss (it fails at {100 * options['fail_loss']:g} %)"
                   if severity == "warning" else f"below the {100 * threshold:g} % warn_loss")
        limits = {"warn_loss": options["warn_loss"], "fail_loss": options["fail_loss"]}
        if opamp is not None:
            findings.append(Finding(
                ID, severity, 100 * loss, 100 * threshold, "%",
                f"{name} sits inside {opamp.path}'s feedback loop (precision rectifier): its "
                f"{format_v(vf(peak))} forward drop is divided by the open-loop gain ({loop_gain:.3g} at the "
                f"band edge), leaving {format_v(drop)} against a {format_v(peak)} peak: {100 * loss:.2g} % of the "
                f"signal lost, {verdict}.",
                (name, opamp.path) + context.elements_at(cathode), margin=1 - loss / options["fail_loss"],
                details={"peak_v": peak, "forward_voltage_v": vf(peak), "effective_drop_v": drop,
                         "loop_gain": loop_gain, "load_ohm": load, "signal_loss_fraction": loss,
                         "input_amplitude_for_half_signal_v": half, **limits},
            ))
            continue
        findings.append(Finding(
            ID, severity, 100 * loss, 100 * threshold, "%",
            f"The expected {format_v(peak)} peak at {name}'s anode meets a {format_v(drop)} forward drop "
            f"({model.name if model else 'default model'} at {peak / load * 1e6:.3g} µA = peak/{load / 1e3:.4g} kΩ), "
            f"so about {100 * loss:.0f} % of the signal never reaches the envelope, {verdict}.",
            (name,) + context.elements_at(cathode), margin=1 - loss / options["fail_loss"],
            suggestion=None if severity == "pass" else PRECISION_RECTIFIER,
            details={"peak_v": peak, "forward_voltage_v": drop, "current_a": peak / load, "load_ohm": load,
                     "signal_loss_fraction": loss, "forward_voltage_at_1ma_v": drop_1ma,
                     "input_amplitude_for_half_signal_v": half, **limits},
        ))
    return findings
