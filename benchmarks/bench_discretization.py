"""Discretization accuracy of the slip stage and throughput of the envelope model.

Run from the repository root:

    python benchmarks/bench_discretization.py [--repeats 5]

Prints (1) the error of every discrete equivalent of the analog slip stage
(thesis sec. 4.4.2; resistor values derived from its corners with C = 10 nF,
docs/fidelity.md) against the analog response at fs = 2 kHz and 50 kHz,
(2) the throughput of the diode + RC envelope model (16 channels, 50 kHz),
(3) the time to generate synthetic trials.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from circuitlab.dsp.discretize import compare_methods  # noqa: E402
from circuitlab.dsp.envelope import EnvelopeDetector  # noqa: E402
from circuitlab.dsp.trials import generate_trial  # noqa: E402
from circuitlab.errors import NumericalWarning  # noqa: E402


def slip_stage_zpk():
    c = 10e-9
    w1 = 1 / (15e3 * c)
    w2 = 1 / (c * math.sqrt(12e3 * 47e3))
    zeta = math.sqrt(12e3 / 47e3)
    return np.zeros(3), np.concatenate([[-w1], np.roots([1, 2 * zeta * w2, w2**2])]), 1 + 100e3 / 1.5e3


def median_time(function, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    z, p, k = slip_stage_zpk()

    print("== slip stage discrete equivalents ==")
    for fs, band, prewarp in ((2_000.0, (100.0, 900.0), 670.0), (50_000.0, (100.0, 5_000.0), 1_000.0)):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", NumericalWarning)
            comparison = compare_methods(z, p, k, fs, band=band, prewarp=prewarp)
        print(comparison.table())
        messages = sorted({str(w.message).split(" (because")[0].split(" because")[0] for w in caught})
        print(f"  warnings: {len(caught)} ({len(messages)} distinct)")
        for message in messages[:3]:
            print("   -", message)
        print()

    print("== envelope model throughput (16 channels, 50 kHz, 1 s of signal) ==")
    fs = 50_000.0
    rng = np.random.default_rng(0)
    x = rng.normal(0, 1.0, (16, int(fs)))
    for label, detector in (
        ("diode, trapezoidal", EnvelopeDetector()),
        ("diode, backward Euler", EnvelopeDetector(integration="backward_euler")),
        ("ideal drop 0.6 V", EnvelopeDetector(rectifier="ideal_drop")),
        ("precision", EnvelopeDetector(rectifier="precision")),
    ):
        detector.simulate(x[:, :100], fs)  # compile / load cache
        seconds = median_time(lambda: detector.simulate(x, fs), args.repeats)
        rate = x.size / seconds
        print(f"  {label:<24} {seconds * 1e3:8.2f} ms  {rate / 1e6:7.2f} M channel-samples/s "
              f"({rate / (16 * fs):6.1f}x real time)")

    print("\n== synthetic trials ==")
    for name, options in (("mems", {}), ("fsr", {}), ("fsr", {"fs": 50_000.0})):
        generate_trial(name, seed=0, **options)
        seconds = median_time(lambda: generate_trial(name, seed=1, **options), args.repeats)
        trial = generate_trial(name, seed=1, **options)
        print(f"  {name} {options or ''}: {trial.signals.shape} in {seconds * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
