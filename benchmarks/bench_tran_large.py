"""Transient at board scale: RC ladders and slip boards in circuitlab and in ngspice, net times.

Workloads (each netlist written to a temporary folder, read by both engines unchanged):

* RC ladders of N sections (``R_k n_{k-1} n_k 1k``, ``C_k n_k 0 1n``, a 1 V pulse 2 ms wide),
  ``tran`` 5 ms at 1 us, node ``n_N`` saved;
* slip boards of K channels (:mod:`slip_board_netlist`: the channel subcircuit of
  designs/slip_board_16, TL074 models of designs/lib/tl074.lib), ``tran`` 0.5 s at 10 us,
  node ``env_K`` saved;
* a one-resistor netlist with the same ``tran`` command: each engine's fixed cost.

circuitlab runs as ``python -m circuitlab tran NETLIST --stop T --step H --node NODE -o FILE``,
ngspice as ``ngspice -b -n DECK`` (the analysis card and a ``wrdata`` of the same node).  Each
figure is the median over ``--repeats`` interleaved runs of whole processes; *net* time is an
engine's median minus its own median for the same command on the one-resistor netlist.  Wall
time and CPU time (user + sys of the child) are both given: on a shared machine wall time
swings with the load.  Peak memory is ``ru_maxrss`` of each child.  The circuitlab runs use the
installed kernels (ahead-of-time build when current, else numba's cache, warmed by a first run
that is not timed).

Usage (from the repository root)::

    python benchmarks/bench_tran_large.py --repeats 3
    python benchmarks/bench_tran_large.py --ladders 200 2000 --boards 16 --repeats 5
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from slip_board_netlist import board_netlist  # noqa: E402

LADDER_TRAN = (5e-3, 1e-6)
BOARD_TRAN = (0.5, 1e-5)


def ladder_netlist(sections: int) -> str:
    """RC ladder of ``sections`` sections (ends with ``.end``)."""
    lines = [f"RC ladder, {sections} sections", "V1 n0 0 PULSE(0 1 0 1u 1u 2m 4m)"]
    for k in range(1, sections + 1):
        lines += [f"R{k} n{k - 1} n{k} 1k", f"C{k} n{k} 0 1n"]
    return "\n".join(lines) + "\n.end\n"


def resistor_netlist() -> str:
    """A source and one resistor, with a capacitor so that both engines integrate something."""
    return "one resistor\nV1 in 0 PULSE(0 1 0 1u 1u 2m 4m)\nR1 in out 1k\nC1 out 0 1n\n.end\n"


def commands(folder: Path, name: str, text: str, node: str, stop: float,
             step: float) -> tuple[list[str], list[str]]:
    """The circuitlab and ngspice command lines of one workload."""
    netlist = folder / f"{name}.cir"
    netlist.write_text(text, encoding="utf-8")
    ours = [sys.executable, "-m", "circuitlab", "tran", str(netlist), "--stop", repr(stop),
            "--step", repr(step), "--node", node, "-o", str(folder / f"{name}.csv")]
    body = text.rstrip()[: -len(".end")]
    deck = folder / f"{name}_ngspice.cir"
    deck.write_text(f"{body}.tran {step!r} {stop!r}\n.control\nrun\n"
                    f"wrdata {folder / (name + '_ngspice.txt')} v({node})\nquit\n.endc\n.end\n",
                    encoding="utf-8")
    return ours, [shutil.which("ngspice") or "ngspice", "-b", "-n", str(deck)]


def timed(command: list[str], env: dict[str, str], timeout: float) -> tuple[float, float, float]:
    """Wall seconds, CPU seconds (user + sys) and peak RSS (MiB) of one child process."""
    errors = tempfile.TemporaryFile()
    start = time.perf_counter()
    process = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=errors)
    deadline = start + timeout
    while True:
        pid, status, usage = os.wait4(process.pid, os.WNOHANG)
        if pid:
            break
        if time.perf_counter() > deadline:
            process.kill()
            os.wait4(process.pid, 0)
            raise TimeoutError(f"{command[0]} timed out after {timeout:g} s")
        time.sleep(0.01)
    wall = time.perf_counter() - start
    code = os.waitstatus_to_exitcode(status)
    if code:
        errors.seek(0)
        error = errors.read().decode(errors="replace").strip().splitlines()
        raise RuntimeError(error[-1] if error else f"exit code {code}")
    return wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024


def measure(ours: list[str], theirs: list[str], repeats: int, env: dict[str, str],
            timeout: float) -> dict[str, float]:
    """Medians of interleaved runs (a first circuitlab run warms the kernel cache, untimed)."""
    timed(ours, env, timeout)
    runs: dict[str, list[tuple[float, float, float]]] = {"ours": [], "ngspice": []}
    for _ in range(repeats):
        runs["ours"].append(timed(ours, env, timeout))
        runs["ngspice"].append(timed(theirs, env, timeout))
    figures = {}
    for engine, samples in runs.items():
        figures[f"{engine}_wall"] = statistics.median(s[0] for s in samples)
        figures[f"{engine}_cpu"] = statistics.median(s[1] for s in samples)
        figures[f"{engine}_rss"] = max(s[2] for s in samples)
    return figures


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ladders", type=int, nargs="*", default=[200, 2000, 20000])
    parser.add_argument("--boards", type=int, nargs="*", default=[16, 64])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--timeout", type=float, default=900.0, help="seconds per run")
    args = parser.parse_args(argv)
    if shutil.which("ngspice") is None:
        raise SystemExit("ngspice is not installed")
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    # the children import circuitlab as an installation does, from Python's bytecode cache: a
    # shell that sets PYTHONDONTWRITEBYTECODE would make every run compile the modules it
    # imports again, which counts in the net time of every module the baseline does not import
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    workloads = [(f"ladder{n}", ladder_netlist(n), f"n{n}", LADDER_TRAN) for n in args.ladders]
    workloads += [(f"board{k}", board_netlist(k), f"env{k}", BOARD_TRAN) for k in args.boards]
    print("| workload | tran | circuitlab wall / CPU s | ngspice wall / CPU s | net circuitlab "
          "wall / CPU s | net ngspice wall / CPU s | net ratio wall / CPU | peak RSS MiB "
          "circuitlab / ngspice |")
    print("|---|---|---|---|---|---|---|---|")
    baselines: dict[tuple[float, float], dict[str, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for name, text, node, (stop, step) in workloads:
            if (stop, step) not in baselines:
                ours, theirs = commands(folder, f"resistor_{len(baselines)}", resistor_netlist(),
                                        "out", stop, step)
                baselines[(stop, step)] = measure(ours, theirs, args.repeats, env, args.timeout)
                base = baselines[(stop, step)]
                print(f"| resistor (baseline) | {step:g} {stop:g} | {base['ours_wall']:.2f} / "
                      f"{base['ours_cpu']:.2f} | {base['ngspice_wall']:.2f} / {base['ngspice_cpu']:.2f} "
                      f"| | | | {base['ours_rss']:.0f} / {base['ngspice_rss']:.0f} |", flush=True)
            base = baselines[(stop, step)]
            ours, theirs = commands(folder, name, text, node, stop, step)
            try:
                figures = measure(ours, theirs, args.repeats, env, args.timeout)
            except (RuntimeError, TimeoutError) as error:
                print(f"| {name} | {step:g} {stop:g} | failed: {error} | | | | | |", flush=True)
                continue
            net = {key: figures[key] - base[key] for key in
                   ("ours_wall", "ours_cpu", "ngspice_wall", "ngspice_cpu")}
            ratio_wall = net["ours_wall"] / net["ngspice_wall"] if net["ngspice_wall"] > 0 else float("nan")
            ratio_cpu = net["ours_cpu"] / net["ngspice_cpu"] if net["ngspice_cpu"] > 0 else float("nan")
            print(f"| {name} | {step:g} {stop:g} | {figures['ours_wall']:.2f} / {figures['ours_cpu']:.2f} "
                  f"| {figures['ngspice_wall']:.2f} / {figures['ngspice_cpu']:.2f} "
                  f"| {net['ours_wall']:.2f} / {net['ours_cpu']:.2f} "
                  f"| {net['ngspice_wall']:.2f} / {net['ngspice_cpu']:.2f} "
                  f"| {ratio_wall:.2f} / {ratio_cpu:.2f} "
                  f"| {figures['ours_rss']:.0f} / {figures['ngspice_rss']:.0f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
