"""Transient benchmark: the slip chain in circuitlab and in ngspice, side by side.

The netlist is the slip stage of ``../shared/reference/ngspice/slip_tran.cir`` (its own
single-pole op-amp subcircuit, 1N4148, 100k || 100n envelope) driven by SIN and PULSE
sources instead of the XSPICE file source: a force step (PULSE, 0.5 V, 50 ms edges) plus a
20 mV, 1.5 kHz slip burst from 0.5 s to 0.7 s (two SIN sources in series).  Both engines
read the same file; each run is a whole process:

    circuitlab tran chain.cir --stop T --step 10u --node env -o env.csv
    ngspice -b chain_T.cir            (tran 10u T; wrdata of v(env) in its .control block)

Wall time and CPU time (user + sys of the child) are medians over ``--repeats`` runs,
interleaved.  The first circuitlab run uses an empty numba cache (``NUMBA_CACHE_DIR`` in a
temporary folder), so its extra time is the one-off compile cost; it is reported
separately and not part of the medians.  The envelope error is
``rms(circuitlab - ngspice) / (max - min of ngspice)`` on the 10 us grid.

Usage (from the repository root)::

    python benchmarks/bench_tran.py --stops 0.8 3 6.5 --repeats 3
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

NETLIST = """* slip chain (thesis 4.4.2) driven by SIN and PULSE sources: force step + 20 mV 1.5 kHz burst
.param GBW=3e6 A0=2e5
.subckt opamp inp inn out
G1 0 p inp inn 1
Rp p 0 {A0}
Cp p 0 {1/(6.283185307179586*GBW)}
E1 out 0 p 0 1
.ends
VF in m1 PULSE(0 0.5 0.1 50m 50m 3 6.5)
VB1 m1 m2 SIN(0 20m 1500 0.5)
VB2 m2 0 SIN(0 -20m 1500 0.7)
C1 in n1 10n
R1 n1 0 15k
X1 n1 fb o1 opamp
R4 fb 0 1.5k
R5 o1 fb 100k
C2 o1 a 10n
C3 a b 10n
R2 a out 12k
R3 b 0 47k
X2 b out out opamp
.model D1N4148 D(Is=2.52n Rs=0.568 N=1.752 Cjo=4p M=0.4 tt=20n)
D1 out env D1N4148
R6 env 0 100k
C6 env 0 100n
"""


def timed(command: list[str], env: dict[str, str]) -> tuple[float, float]:
    """Wall and child CPU seconds of one process run."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(command, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode:
        raise SystemExit(f"{' '.join(command)} failed:\n{done.stdout}\n{done.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def nrmse(reference_time, reference, time_, value, stop: float, step: float) -> float:
    grid = np.arange(0.0, stop + step / 2, step)
    a = np.interp(grid, reference_time, reference)
    b = np.interp(grid, time_, value)
    return float(np.sqrt(np.mean((a - b) ** 2)) / (a.max() - a.min()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--stops", type=float, nargs="+", default=[0.8, 3.0, 6.5])
    parser.add_argument("--step", type=float, default=10e-6)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    ngspice = shutil.which("ngspice")
    if ngspice is None:
        raise SystemExit("ngspice is not installed")
    with tempfile.TemporaryDirectory() as folder:
        work = Path(folder)
        env = dict(os.environ, NUMBA_CACHE_DIR=str(work / "numba-cache"),
                   PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
        chain = work / "chain.cir"
        chain.write_text(NETLIST + ".end\n")
        circuitlab = [sys.executable, "-m", "circuitlab", "tran", str(chain), "--step",
                      f"{args.step:g}", "--node", "env"]
        # cold start: empty numba cache (compiles the kernels), then warm runs
        cold_wall, cold_cpu = timed(circuitlab + ["--stop", "0.01", "-o", str(work / "cold.csv")],
                                    env)
        warm_wall, warm_cpu = timed(circuitlab + ["--stop", "0.01", "-o", str(work / "warm.csv")],
                                    env)
        print(f"first run (compile, 0.01 s simulated): {cold_wall:.2f} s wall, {cold_cpu:.2f} s CPU; "
              f"same run cached: {warm_wall:.2f} s wall, {warm_cpu:.2f} s CPU; compile cost "
              f"{cold_wall - warm_wall:.1f} s")
        rows = []
        for stop in args.stops:
            deck = work / f"chain_{stop:g}.cir"
            ng_out = work / f"env_{stop:g}.txt"
            deck.write_text(NETLIST + f".control\nset wr_singlescale\ntran {args.step:g} {stop:g}\n"
                            f"wrdata {ng_out} v(env)\nquit\n.endc\n.end\n")
            cl_out = work / f"env_{stop:g}.csv"
            times = {"circuitlab": [], "ngspice": []}
            for _ in range(args.repeats):
                times["ngspice"].append(timed([ngspice, "-b", "-n", str(deck)], env))
                times["circuitlab"].append(timed(circuitlab + ["--stop", f"{stop:g}", "-o",
                                                               str(cl_out)], env))
            ng = np.loadtxt(ng_out)
            cl = np.loadtxt(cl_out, delimiter=",", skiprows=1)
            error = nrmse(ng[:, 0], ng[:, 1], cl[:, 0], cl[:, 1], stop, args.step)
            medians = {name: (statistics.median(w for w, _ in runs), statistics.median(c for _, c in runs))
                       for name, runs in times.items()}
            rows.append((stop, medians, error, ng.shape[0], cl.shape[0]))
            cw, cc = medians["circuitlab"]
            nw, nc = medians["ngspice"]
            print(f"stop {stop:g} s: circuitlab {cw:.2f} s wall / {cc:.2f} s CPU, ngspice {nw:.2f} s "
                  f"wall / {nc:.2f} s CPU, ratio {cw / nw:.2f} (wall) {cc / nc:.2f} (CPU), "
                  f"envelope NRMSE {error:.2e} ({ng.shape[0]} ngspice points, {cl.shape[0]} rows)")
        stats = subprocess.run(circuitlab + ["--stop", f"{args.stops[-1]:g}", "-o",
                                             str(work / "stats.csv"), "--stats"],
                               env=env, capture_output=True, text=True).stderr.strip()
        print(stats)


if __name__ == "__main__":
    main()
