"""Discrete-time signal processing for slip detection.

Modules (import the one you need; nothing heavy is imported here):

``circuitlab.dsp.filters``
    Validated IIR filter design as second-order sections (Butterworth band-pass
    with gain, elliptic band-stops) and their cascade.
``circuitlab.dsp.pipeline``
    The digital slip-detection pipeline of the thesis (filter network,
    rectification and power, sliding RMS envelope, ON/OFF decision, channel
    AND/OR logic) as composable stages with explicit state, a fused fast batch
    path and a per-sample streaming path.
``circuitlab.dsp.presets``
    The ``mems`` and ``fsr`` configurations and :func:`~circuitlab.dsp.presets.preset`.
``circuitlab.dsp.metrics``
    Detection delay, true-positive rate and false-positive percentage as the
    thesis defines them.
"""
