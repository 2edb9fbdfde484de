"""Benchmark of the digital slip pipeline (issue 6).

1. Batch: the whole pipeline (filter network, rectification + power, RMS
   envelope, decision, channel logic) on 16 channels of a long recording,
   against ``scipy.signal.sosfilt`` alone on the same SOS sections, in the
   same run, interleaved repetitions, medians.  Goal: throughput ratio
   (pipeline samples/s / sosfilt samples/s) >= 0.8.
2. Streaming with one-sample chunks, 16 channels: ``SlipStreamer.step`` (the
   real-time path) and, for reference, ``SlipPipeline.process`` with an
   immutable state per sample.  Goal: >= 10x real time at 2 kHz, i.e.
   >= 320,000 channel-samples/s (16 ch x 2000 Hz = 32,000 real time).

Usage::

    python benchmarks/bench_slip_pipeline.py [--minutes 10] [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from scipy.signal import sosfilt  # noqa: E402

from circuitlab.dsp.pipeline import SlipPipeline  # noqa: E402
from circuitlab.dsp.presets import preset  # noqa: E402


def _signal(n_channels: int, n_samples: int, fs: float) -> np.ndarray:
    rng = np.random.default_rng(0)
    t = np.arange(n_samples) / fs
    x = 1.5 + 0.2 * np.sin(2 * np.pi * 0.5 * t)[None, :] + 0.01 * rng.standard_normal((n_channels, n_samples))
    return np.ascontiguousarray(x)


def batch(name: str, minutes: float, repeats: int) -> dict[str, float]:
    config = preset(name) if name == "fsr" else preset(name, fs=2000.0)
    pipeline = SlipPipeline(config)
    n_channels = 16
    x = _signal(n_channels, int(minutes * 60 * config.fs), config.fs)
    sos = np.array(pipeline.sos)
    pipeline.run_batch(x[:, :1000])  # compile / load the cached kernel
    sosfilt(sos, x[:, :1000], axis=1)
    t_sos, t_pipe = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        sosfilt(sos, x, axis=1)
        t_sos.append(time.perf_counter() - start)
        start = time.perf_counter()
        pipeline.run_batch(x)
        t_pipe.append(time.perf_counter() - start)
    samples = x.size
    m_sos, m_pipe = statistics.median(t_sos), statistics.median(t_pipe)
    return {
        "sections": sos.shape[0],
        "channel_samples": samples,
        "sosfilt_s": m_sos,
        "pipeline_s": m_pipe,
        "sosfilt_rate": samples / m_sos,
        "pipeline_rate": samples / m_pipe,
        "ratio": m_sos / m_pipe,
    }


def streaming(repeats: int, seconds_of_data: float = 2.0) -> dict[str, float]:
    config = preset("fsr")
    pipeline = SlipPipeline(config)
    n_channels = 16
    n = int(seconds_of_data * config.fs)
    x = _signal(n_channels, n, config.fs)
    columns = [np.ascontiguousarray(x[:, k]) for k in range(n)]
    rates = []
    for _ in range(repeats):
        streamer = pipeline.streamer(n_channels)
        streamer.step(columns[0])
        start = time.perf_counter()
        for column in columns:
            streamer.step(column)
        rates.append(n * n_channels / (time.perf_counter() - start))
    # the immutable-state chunk API with one-sample chunks, for reference
    chunk_rates = []
    for _ in range(max(1, repeats // 2)):
        state = pipeline.initial_state(n_channels)
        m = n // 4
        start = time.perf_counter()
        for k in range(m):
            _, state = pipeline.process(x[:, k:k + 1], state)
        chunk_rates.append(m * n_channels / (time.perf_counter() - start))
    real_time = n_channels * config.fs
    step_rate = statistics.median(rates)
    chunk_rate = statistics.median(chunk_rates)
    return {
        "step_rate": step_rate,
        "step_margin": step_rate / real_time,
        "step_us": 1e6 * n_channels / step_rate,
        "chunk_rate": chunk_rate,
        "chunk_margin": chunk_rate / real_time,
        "real_time": real_time,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0, help="recording length (default 10)")
    parser.add_argument("--repeats", type=int, default=5, help="repetitions (default 5)")
    args = parser.parse_args()
    print(f"# 16 channels x 2 kHz x {args.minutes:g} min, {args.repeats} repetitions, medians")
    for name in ("fsr", "mems"):
        r = batch(name, args.minutes, args.repeats)
        label = "fsr" if name == "fsr" else "mems filters at 2 kHz"
        print(
            f"batch {label}: {r['sections']} sections, {r['channel_samples']:.3g} channel-samples; "
            f"sosfilt {r['sosfilt_s']:.3f} s ({r['sosfilt_rate'] / 1e6:.1f} M/s), "
            f"pipeline {r['pipeline_s']:.3f} s ({r['pipeline_rate'] / 1e6:.1f} M/s), "
            f"ratio {r['ratio']:.2f} (goal >= 0.8)"
        )
    s = streaming(args.repeats)
    print(
        f"streaming 1-sample chunks, 16 ch: step() {s['step_rate']:.3g} channel-samples/s "
        f"({s['step_us']:.1f} us per 16-channel sample) = {s['step_margin']:.0f}x real time "
        f"(goal >= 10x = {10 * s['real_time']:.0f}/s); process() with immutable state "
        f"{s['chunk_rate']:.3g}/s = {s['chunk_margin']:.0f}x"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
