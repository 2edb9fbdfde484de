"""Report generation and resistor-exploration timing (built-in engine only).

Run: ``python benchmarks/bench_report.py [--repeat 3]``.  Prints the median wall time of
``build_report`` for each shipped design (warm: numba kernels already cached) and of the
explorer searches.  Record the figures in benchmarks/README.md, section "Reports and exploration".
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _median(function, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        function()
        times.append(time.perf_counter() - started)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    from circuitlab.explore import explore_rw, explore_sallen_key
    from circuitlab.report.build import build_report

    for name in ("slip_stage", "accelerometer_rc", "fsr_force_channel"):
        folder = ROOT / "designs" / name
        if not (folder / "design.toml").exists():
            continue
        with tempfile.TemporaryDirectory() as out:
            build_report(folder, Path(out) / "warmup")
            seconds = _median(lambda: build_report(folder, Path(out) / "r"), args.repeat)
            files = len(list((Path(out) / "r").iterdir()))
        print(f"build_report {name:18s} median {seconds:6.2f} s  ({files} files)")
    for series in ("E12", "E24", "E96"):
        seconds = _median(lambda: explore_rw(series=series), args.repeat)
        print(f"explore_rw {series}                 median {seconds * 1e3:6.1f} ms")
    seconds = _median(lambda: explore_sallen_key(f0=670, zeta=0.5, series="E96"), args.repeat)
    print(f"explore_sallen_key E96 x E6 (4.6 M) median {seconds:6.2f} s")


if __name__ == "__main__":
    main()
