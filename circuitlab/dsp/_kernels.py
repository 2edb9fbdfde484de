"""Compiled per-sample kernels of the slip pipeline (numba, ``cache=True``).

Private module: the public API is :mod:`circuitlab.dsp.pipeline`.  Every kernel
updates the state arrays it is given *in place* and writes into preallocated
outputs, so the same code serves batch processing (one call over the whole
recording), chunked streaming and the one-sample ``step`` path; results are
therefore identical bit for bit however the input is split.

Sliding-window sums without subtraction
---------------------------------------
A window sum ``S[n] = v[n-h+1] + ... + v[n]`` is computed with the block
(van Herk / Gil-Werman) decomposition: time is cut into blocks of ``h``
samples aligned at sample 0; ``P`` is the running sum from the start of the
current block, ``Q`` the suffix sums of the previous block.  Then
``S[n] = Q[n-h+1] + P[n]`` (or ``P[n]`` alone when the window is exactly one
block).  No value is ever subtracted, so there is no cancellation and no
drift: every window sum is a sum of at most ``h`` non-negative terms, with a
relative error below ``h * eps`` at any time, after hours of data as after
seconds.  Cost: two additions per sample plus one ``h``-sample reverse
cumulative sum per block, i.e. O(1) amortized per sample.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Codes shared with pipeline.py.
RECTIFY_FULL = 0
RECTIFY_HALF = 1
DECISION_MEAN = 0
DECISION_ALL = 1


@njit(cache=True, inline="always")
def _rectify_power(y: float, half: bool, power_code: int, power: float) -> float:
    if half:
        r = y if y > 0.0 else 0.0
    else:
        r = abs(y)
    if power_code == 1:
        return r
    if power_code == 2:
        return r * r
    if power_code == 3:
        return r * r * r
    return r**power


@njit(cache=True, inline="always")
def _window_push(value, c, position, h, prefix, suffix, buffer):  # noqa: ANN001, ANN202
    """Push ``value`` for channel ``c`` at block position ``position``; return the window sum."""
    if position == 0:
        running = value
    else:
        running = prefix[c] + value
    prefix[c] = running
    buffer[c, position] = value
    if position + 1 < h:
        total = suffix[c, position + 1] + running
    else:
        total = 0.0 + running
        # block complete: its suffix sums serve the next block
        accumulator = buffer[c, h - 1]
        suffix[c, h - 1] = accumulator
        for j in range(h - 2, -1, -1):
            accumulator = buffer[c, j] + accumulator
            suffix[c, j] = accumulator
    return total


@njit(cache=True)
def window_sum_kernel(values, h, position0, prefix, suffix, buffer, out):  # noqa: ANN001, ANN201
    """Causal sliding sums over ``h`` samples (zero history) of ``values`` (C, N) into ``out``."""
    n_channels, n_samples = values.shape
    for c in range(n_channels):
        position = position0
        for n in range(n_samples):
            out[c, n] = _window_push(values[c, n], c, position, h, prefix, suffix, buffer)
            position += 1
            if position == h:
                position = 0


@njit(cache=True)
def run_length_kernel(envelope, threshold, h, run, out):  # noqa: ANN001, ANN201
    """``out[c, n]`` is true when ``envelope[c, n-h+1 .. n] > threshold`` throughout."""
    n_channels, n_samples = envelope.shape
    for c in range(n_channels):
        length = run[c]
        for n in range(n_samples):
            if envelope[c, n] > threshold:
                if length < h:
                    length += 1
            else:
                length = 0
            out[c, n] = length >= h
        run[c] = length


@njit(cache=True)
def channel_logic_kernel(decisions, groups, out_groups, out_final):  # noqa: ANN001, ANN201
    """AND within each group (rows of ``groups``, 0-based, padded with -1), OR across groups."""
    n_groups, width = groups.shape
    n_samples = decisions.shape[1]
    for n in range(n_samples):
        any_group = False
        for g in range(n_groups):
            all_on = True
            for k in range(width):
                channel = groups[g, k]
                if channel < 0:
                    break
                if not decisions[channel, n]:
                    all_on = False
                    break
            out_groups[g, n] = all_on
            any_group = any_group or all_on
        out_final[n] = any_group


@njit(cache=True)
def fused_kernel(  # noqa: ANN201, PLR0913
    x,
    sos,
    zi,
    started,
    zi_unit,
    steady,
    half,
    power_code,
    power,
    h,
    env_position0,
    env_prefix,
    env_suffix,
    env_buffer,
    decision_mode,
    threshold,
    hd,
    dec_position0,
    dec_prefix,
    dec_suffix,
    dec_buffer,
    run,
    keep_filtered,
    out_filtered,
    keep_envelope,
    out_envelope,
    out_decisions,
):
    """Whole per-channel pipeline in one pass; returns -1 or the flat index of a non-finite input.

    Filter: transposed direct form II per section, exactly the arithmetic of
    ``scipy.signal.sosfilt``.  ``started[c] == 0`` means channel ``c`` has not
    seen a sample yet; with ``steady`` its filter state is then set to the
    step steady state ``zi_unit * x[c, 0]`` (``scipy.signal.sosfilt_zi``).
    """
    n_channels, n_samples = x.shape
    n_sections = sos.shape[0]
    for c in range(n_channels):
        if n_samples > 0 and started[c] == 0:
            if steady:
                first = x[c, 0]
                for s in range(n_sections):
                    zi[c, s, 0] = zi_unit[s, 0] * first
                    zi[c, s, 1] = zi_unit[s, 1] * first
            started[c] = 1
        env_position = env_position0
        dec_position = dec_position0
        length = run[c]
        for n in range(n_samples):
            value = x[c, n]
            if not math.isfinite(value):
                return c * n_samples + n
            current = 1.0 * value
            for s in range(n_sections):
                new = sos[s, 0] * current + zi[c, s, 0]
                zi[c, s, 0] = sos[s, 1] * current - sos[s, 4] * new + zi[c, s, 1]
                zi[c, s, 1] = sos[s, 2] * current - sos[s, 5] * new
                current = new
            if keep_filtered:
                out_filtered[c, n] = current
            r = _rectify_power(current, half, power_code, power)
            total = _window_push(r * r, c, env_position, h, env_prefix, env_suffix, env_buffer)
            envelope = math.sqrt(total / h)
            env_position += 1
            if env_position == h:
                env_position = 0
            if keep_envelope:
                out_envelope[c, n] = envelope
            if decision_mode == DECISION_MEAN:
                window_total = _window_push(
                    envelope, c, dec_position, hd, dec_prefix, dec_suffix, dec_buffer
                )
                on = window_total / hd > threshold
                dec_position += 1
                if dec_position == hd:
                    dec_position = 0
            else:
                if envelope > threshold:
                    if length < hd:
                        length += 1
                else:
                    length = 0
                on = length >= hd
            out_decisions[c, n] = on
        run[c] = length
    return -1


def warm_up() -> None:
    """Compile (or load from the cache) every kernel with the types the pipeline uses."""
    x = np.zeros((1, 2))
    sos = np.array([[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]])
    zi = np.zeros((1, 1, 2))
    started = np.zeros(1, dtype=np.int64)
    prefix = np.zeros(1)
    suffix = np.zeros((1, 2))
    buffer = np.zeros((1, 2))
    run = np.zeros(1, dtype=np.int64)
    out = np.zeros((1, 2))
    decisions = np.zeros((1, 2), dtype=np.bool_)
    fused_kernel(
        x, sos, zi, started, zi[0], True, False, 1, 1.0, 2, 0, prefix, suffix, buffer,
        0, 0.5, 2, 0, prefix.copy(), suffix.copy(), buffer.copy(), run, False, out, False,
        out, decisions,
    )
    window_sum_kernel(x, 2, 0, prefix, suffix, buffer, out)
    run_length_kernel(x, 0.5, 2, run, decisions)
    channel_logic_kernel(
        decisions, np.zeros((1, 1), dtype=np.int64), np.zeros((1, 2), dtype=np.bool_),
        np.zeros(2, dtype=np.bool_),
    )
