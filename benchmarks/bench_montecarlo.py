"""Monte Carlo throughput: circuitlab ``mc`` against an ngspice ``alter`` loop, same run.

Slip stage with single-pole op-amps (``../shared/reference/ngspice/slip_ac.cir``),
R 1 %, C 5 %, Gaussian with tol = 3 sigma, gain at 10 kHz.

* ngspice: the ``alter`` loop of ``slip_mc.cir`` with 3,000 runs, twice: as
  published (``ac dec 50 1 1e6`` + ``meas``, 301 points per run) and with a
  single-frequency ``ac lin 1 10e3 10e3`` (the fastest loop for this metric).
* circuitlab: ``python -m circuitlab mc ... --n N --seed 1 --json`` as a whole
  process (interpreter start-up, imports, netlist, model build, sampling,
  evaluation, JSON), for N = 1e6, 2e6, 1e7, serial and ``--workers 2``.

Wall times are medians over ``--repeat`` interleaved rounds; peak memory is
the child's ``ru_maxrss`` from ``os.wait4``.

    python benchmarks/bench_montecarlo.py [--repeat 5] [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT.parent / "shared" / "reference" / "ngspice"


def timed(command: list[str], cwd: Path) -> tuple[float, float, str]:
    """Wall time (s), peak RSS (MB) and stdout of one process."""
    with tempfile.TemporaryFile("w+") as out:
        start = time.perf_counter()
        process = subprocess.Popen(command, cwd=cwd, stdout=out, stderr=subprocess.DEVNULL)
        _pid, status, usage = os.wait4(process.pid, 0)
        wall = time.perf_counter() - start
        process.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        text = out.read()
    return wall, usage.ru_maxrss / 1024.0, text


def ngspice_netlists(folder: Path, runs: int) -> dict[str, Path]:
    text = (REFERENCE / "slip_mc.cir").read_text().replace("let N = 1000", f"let N = {runs}")
    published = folder / "mc_dec50.cir"
    published.write_text(text)
    single = folder / "mc_1f.cir"
    single.write_text(text.replace("  ac dec 50 1 1e6\n  meas ac g10k find vdb(out) at=10e3\n",
                                   "  ac lin 1 10e3 10e3\n  let g10k = vdb(out)[0]\n"))
    return {"ngspice 301 points/run": published, "ngspice 1 point/run": single}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--runs", type=int, default=3000, help="ngspice alter-loop runs")
    parser.add_argument("--quick", action="store_true", help="skip 1e7 samples")
    args = parser.parse_args()
    netlist = REFERENCE / "slip_ac.cir"
    mc = [sys.executable, "-m", "circuitlab", "mc", str(netlist), "--node", "out", "--freq", "10k",
          "--tol", "R*=1%", "--tol", "C*=5%", "--seed", "1", "--json", "--no-progress"]
    cases: dict[str, list[str]] = {}
    with tempfile.TemporaryDirectory() as folder:
        for name, path in ngspice_netlists(Path(folder), args.runs).items():
            cases[name] = ["ngspice", "-b", str(path)]
        sizes = [1_000_000, 2_000_000] + ([] if args.quick else [10_000_000])
        for n in sizes:
            cases[f"circuitlab n={n:.0e}"] = mc + ["--n", str(n)]
            cases[f"circuitlab n={n:.0e} workers=2"] = mc + ["--n", str(n), "--workers", "2"]
        walls: dict[str, list[float]] = {name: [] for name in cases}
        peaks: dict[str, float] = {name: 0.0 for name in cases}
        checks: dict[str, dict] = {}
        for _round in range(args.repeat):
            for name, command in cases.items():
                wall, peak, text = timed(command, ROOT)
                walls[name].append(wall)
                peaks[name] = max(peaks[name], peak)
                if name.startswith("circuitlab"):
                    checks[name] = json.loads(text.strip().splitlines()[-1])
    rows = []
    for name in cases:
        median = statistics.median(walls[name])
        samples = args.runs if name.startswith("ngspice") else int(float(name.split("n=")[1].split()[0]))
        rows.append((name, samples, median, samples / median, peaks[name]))
    reference = {name: rate for name, _s, _m, rate, _p in rows if name.startswith("ngspice")}
    print(f"| case | samples | median wall (s) | samples/s | x ngspice 1 pt | x ngspice 301 pts | peak RSS (MB) |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name, samples, median, rate, peak in rows:
        print(f"| {name} | {samples:,} | {median:.3f} | {rate:,.0f} | "
              f"{rate / reference['ngspice 1 point/run']:.0f} | {rate / reference['ngspice 301 points/run']:.0f} | "
              f"{peak:.0f} |")
    for name, data in checks.items():
        print(f"{name}: mean {data['mean']:.6f} dB, std {data['std']:.6f} dB, method {data['method']}")
    print("all wall times:", json.dumps({k: [round(x, 3) for x in v] for k, v in walls.items()}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
