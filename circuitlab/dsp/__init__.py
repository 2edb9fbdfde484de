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
``circuitlab.dsp.discretize``
    Discrete-time equivalents of an analog ZPK (Tustin with and without
    pre-warping, ZOH, FOH, matched pole-zero, impulse invariance) with error
    reports and faithfulness warnings.
``circuitlab.dsp.blocks``
    Analog blocks of a circuit (transfer between two nodes) as ZPK, and the
    slip stage as a linear block plus its diode envelope.
``circuitlab.dsp.envelope``
    Sample-by-sample diode (or precision) rectifier into an RC envelope.
``circuitlab.dsp.trials``
    Seeded synthetic slip trials with ground truth (MEMS and FSR protocols).
``circuitlab.dsp.spectra``
    Welch PSD (thesis eq. 2.3-2.5), spectrogram, band energy and band suggestion.
``circuitlab.dsp.compare``
    The analog-versus-discrete-versus-digital slip detection comparison.
"""
