"""Board-scale benchmark: large circuits in circuitlab and in ngspice, whole processes, net times.

Workloads (each netlist written to a temporary folder, read by both engines unchanged):

* RC ladders of N sections (``R_i n_{i-1} n_i 1k``, ``C_i n_i 0 1n``) driven by ``V1``;
* slip boards of K channels: K instances of the slip stage (C1/R1 high-pass, gain 1 + R5/R4,
  unity-gain Sallen-Key, 1N4148 and R6 || C6 envelope, TL074 models from designs/lib/tl074.lib),
  each channel driven by its own 5 mV, 1.5 kHz source;
* a one-resistor netlist, the start-up baseline of each engine.

Analyses: ``op``; ``ac`` 301 points (1 Hz - 1 MHz, 50 per decade) of the last node; ``tran``.
circuitlab runs as ``python -m circuitlab CMD NETLIST ... -o FILE``, ngspice as
``ngspice -b -n DECK`` with the analysis card and a ``wrdata`` of the same node.  A Python
process cannot start in ngspice's ~10 ms, so besides the whole-process medians the table gives
*net* times: each engine's time minus its own time for the same command on the one-resistor
netlist.  That run is repeated beside every timed run of a workload, and the net is the median of
these paired differences: a shared machine's slower or faster spells (runs of one command differ
by tens of milliseconds between minutes) then cancel out of each pair instead of entering the
difference of two medians measured minutes apart.  Each command runs once untimed first; the children run with Python's
bytecode cache (as an installed package does, whatever the calling shell's
``PYTHONDONTWRITEBYTECODE``).  Peak RSS of each child (``ru_maxrss``) is reported; a run past
``--timeout`` is killed and reported as timed out.  The figures go to
``benchmarks/results/board.json`` and the plot of net time against size to
``benchmarks/board_scaling.png``.

Usage (from the repository root)::

    python benchmarks/bench_board.py --repeats 3
    python benchmarks/bench_board.py --ladders 200 2000 --boards 16 --analyses ac op --repeats 5
"""

from __future__ import annotations

import argparse
import json
import os
import threading
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
TL074 = ROOT / "designs" / "lib" / "tl074.lib"

SLIP_CHANNEL = """.subckt SLIPCH in out env
C1 in n1 10n
R1 n1 0 15k
X1 n1 fb o1 TL074
R4 fb 0 1.5k
R5 o1 fb 100k
C2 o1 a 10n
C3 a b 10n
R2 a out 12k
R3 b 0 47k
X2 b out out TL074
D1 out env D1N4148
R6 env 0 100k
C6 env 0 100n
.ends SLIPCH
"""


def resistor_netlist() -> tuple[str, str]:
    """One source and one resistor: the engines' fixed cost."""
    return "* one resistor\nV1 in 0 dc 1 ac 1\nR1 in 0 1k\n", "in"


def ladder_netlist(sections: int) -> tuple[str, str]:
    """RC ladder of ``sections`` sections; returns the text and the last node."""
    lines = [f"* RC ladder, {sections} sections", "V1 n0 0 dc 1 ac 1 pulse(0 1 0 1u 1u 1 2)"]
    for index in range(1, sections + 1):
        lines.append(f"R{index} n{index - 1} n{index} 1k")
        lines.append(f"C{index} n{index} 0 1n")
    return "\n".join(lines) + "\n", f"n{sections}"


def board_netlist(channels: int) -> tuple[str, str]:
    """Slip board of ``channels`` slip stages; returns the text and the last channel's output."""
    lines = [f"* slip board, {channels} channels",
             ".model D1N4148 D(Is=2.52n Rs=0.568 N=1.752 Cjo=4p M=0.4 tt=20n)",
             f".include {TL074}", SLIP_CHANNEL]
    for index in range(1, channels + 1):
        lines.append(f"V{index} in{index} 0 dc 0 ac 1 sin(0 5m 1.5k)")
        lines.append(f"X{index} in{index} out{index} env{index} SLIPCH")
    return "\n".join(lines) + "\n", f"out{channels}"


def analysis_cards(analysis: str, tran_stop: float, tran_step: float) -> tuple[list[str], str]:
    """circuitlab arguments and the ngspice analysis card of one analysis."""
    if analysis == "ac":
        return ["--fstart", "1", "--fstop", "1e6", "--ppd", "50"], ".ac dec 50 1 1meg"
    if analysis == "tran":
        return ["--stop", repr(tran_stop), "--step", repr(tran_step)], f".tran {tran_step} {tran_stop}"
    return [], ".op"


def commands(folder: Path, name: str, text: str, node: str, analysis: str,
             tran_stop: float, tran_step: float) -> tuple[list[str], list[str]]:
    """The circuitlab and ngspice command lines of one workload."""
    netlist = folder / f"{name}.cir"
    netlist.write_text(text + ".end\n", encoding="utf-8")
    extra, card = analysis_cards(analysis, tran_stop, tran_step)
    output = folder / f"{name}_{analysis}.csv"
    ours = [sys.executable, "-m", "circuitlab", analysis, str(netlist)]
    if analysis != "op":
        ours += ["--node", node, *extra, "-o", str(output)]
    deck = folder / f"{name}_{analysis}_ngspice.cir"
    write = "print all > /dev/null" if analysis == "op" else \
        f"wrdata {folder / (name + '_' + analysis + '_ngspice.txt')} v({node})"
    deck.write_text(f"{text}{card}\n.control\nrun\n{write}\nquit\n.endc\n.end\n", encoding="utf-8")
    return ours, [shutil.which("ngspice") or "ngspice", "-b", "-n", str(deck)]


class TimedOut(Exception):
    """A child process that ran past the timeout (killed)."""


def timed(command: list[str], env: dict[str, str],
          timeout: float | None = None) -> tuple[float, float, float]:
    """Wall seconds, peak RSS (MiB, this child's own ru_maxrss from wait4) and CPU seconds of a child."""
    with tempfile.TemporaryFile() as errors:
        start = time.perf_counter()
        process = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=errors)
        killer = threading.Timer(timeout, process.kill) if timeout else None
        if killer is not None:
            killer.start()
        _, status, rusage = os.wait4(process.pid, 0)
        wall = time.perf_counter() - start
        if killer is not None:
            killer.cancel()
        process.returncode = os.waitstatus_to_exitcode(status)
        if timeout and wall >= timeout and process.returncode:
            raise TimedOut(f"timed out after {timeout:g} s")
        if process.returncode:
            errors.seek(0)
            lines = errors.read().decode(errors="replace").strip().splitlines()
            raise RuntimeError(lines[-1] if lines else f"exit code {process.returncode}")
    return wall, rusage.ru_maxrss / 1024, rusage.ru_utime + rusage.ru_stime


def run_pair(ours: list[str], theirs: list[str], repeats: int, env: dict[str, str],
             with_ngspice: bool, timeout: float | None = None,
             baseline: tuple[list[str], list[str]] | None = None) -> dict[str, Any]:
    """Interleaved repeats after one untimed run of each (bytecode and file caches warm); medians
    of wall and CPU time, peak RSS of each engine's child.

    With ``baseline`` (the one-resistor commands of the same analysis) each repeat also runs
    them, right after the engine's own run: the net figures are the medians of the paired
    differences, so that a slower or faster spell of a shared machine cancels out of each pair.
    """
    keys = ("ours", "rss_mib", "cpu", "ngspice", "ngspice_rss_mib", "ngspice_cpu",
            "net_ours", "net_cpu", "net_ngspice", "net_ngspice_cpu")
    figures: dict[str, list[float]] = {key: [] for key in keys}
    engines = [("", ours, baseline[0] if baseline else None)]
    if with_ngspice:
        engines.append(("ngspice", theirs, baseline[1] if baseline else None))
    for _, command, base in engines:
        for each in (command, base) if base else (command,):
            try:
                timed(each, env, timeout)
            except (TimedOut, RuntimeError):
                pass  # reported by the timed runs below
    for _ in range(repeats):
        for prefix, command, base in engines:
            try:
                wall, peak, cpu = timed(command, env, timeout)
            except (TimedOut, RuntimeError) as error:
                if prefix:
                    return {"error": f"ngspice: {error}", "ours": statistics.median(figures["ours"])}
                return {"error": str(error)}
            name = prefix or "ours"
            figures[name].append(wall)
            figures[f"{prefix}_rss_mib" if prefix else "rss_mib"].append(peak)
            figures[f"{prefix}_cpu" if prefix else "cpu"].append(cpu)
            if base:
                base_wall, _, base_cpu = timed(base, env, timeout)
                figures[f"net_{name}"].append(wall - base_wall)
                figures[f"net_{prefix}_cpu" if prefix else "net_cpu"].append(cpu - base_cpu)
    result: dict[str, Any] = {key: (max(values) if key.endswith("rss_mib") else statistics.median(values))
                              for key, values in figures.items() if values}
    # how far the paired nets spread (first and third quartiles): a net inside its own spread's
    # width is not resolved by whole-process timing on a shared machine
    result.update({f"{key}_quartiles": [round(q, 6) for q in statistics.quantiles(values, n=4)[::2]]
                   for key, values in figures.items() if key.startswith("net_") and len(values) > 1})
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ladders", type=int, nargs="*", default=[200, 2000, 20000])
    parser.add_argument("--boards", type=int, nargs="*", default=[16, 64])
    parser.add_argument("--analyses", nargs="*", default=["op", "ac", "tran"],
                        choices=["op", "ac", "tran"])
    parser.add_argument("--ladder-tran", type=float, nargs=2, default=[5e-3, 1e-6],
                        metavar=("STOP", "STEP"), help="ladder transient (default 5 ms at 1 us)")
    parser.add_argument("--board-tran", type=float, nargs=2, default=[0.5, 1e-5],
                        metavar=("STOP", "STEP"), help="board transient (default 0.5 s at 10 us)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--timeout", type=float, default=300.0,
                        help="seconds before one run is killed (reported as timed out)")
    parser.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "board.json",
                        help="where the figures are written")
    parser.add_argument("--plot", default=str(ROOT / "benchmarks" / "board_scaling.png"),
                        help="PNG of net time against size (needs matplotlib); '' for none")
    args = parser.parse_args(argv)
    with_ngspice = shutil.which("ngspice") is not None
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    # the children import circuitlab as an installation does, from Python's bytecode cache: a
    # shell that sets PYTHONDONTWRITEBYTECODE would make every run compile the modules it
    # imports again, which counts in the net time of every module the baseline does not import
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    workloads = [("resistor", *resistor_netlist(), (1e-3, 1e-6))]
    workloads += [(f"ladder{n}", *ladder_netlist(n), tuple(args.ladder_tran)) for n in args.ladders]
    workloads += [(f"board{k}", *board_netlist(k), tuple(args.board_tran)) for k in args.boards]
    print("| workload | analysis | circuitlab s | ngspice s | net circuitlab s | net ngspice s "
          "| net ratio | net CPU circuitlab / ngspice s | CPU ratio | peak RSS MiB circuitlab / ngspice |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    baseline: dict[str, dict[str, float]] = {}
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        base_commands = {}
        for name, text, node, (stop, step) in workloads:
            for analysis in args.analyses:
                ours, theirs = commands(folder, name, text, node, analysis, stop, step)
                if name == "resistor":
                    base_commands[analysis] = (ours, theirs)
                figures = run_pair(ours, theirs, args.repeats, env, with_ngspice, args.timeout,
                                   None if name == "resistor" else base_commands.get(analysis))
                rows.append({"workload": name, "analysis": analysis, **figures})
                if name == "resistor":
                    baseline[analysis] = figures
                if "error" in figures:
                    print(f"| {name} | {analysis} | {figures['error']} | | | | | |", flush=True)
                    continue
                base = baseline.get(analysis, {})
                nan = float("nan")
                # paired nets (each run minus the one-resistor run beside it) where measured
                net_ours = figures.get("net_ours", figures["ours"] - base.get("ours", 0.0))
                net_ngspice = figures.get("net_ngspice", figures.get("ngspice", nan) - base.get("ngspice", 0.0))
                ratio = net_ours / net_ngspice if net_ngspice > 0 else nan
                cpu_ours = figures.get("net_cpu", figures["cpu"] - base.get("cpu", 0.0))
                cpu_ngspice = figures.get("net_ngspice_cpu",
                                          figures.get("ngspice_cpu", nan) - base.get("ngspice_cpu", 0.0))
                cpu_ratio = cpu_ours / cpu_ngspice if cpu_ngspice > 0 else nan
                rows[-1].update(net_ours=net_ours, net_ngspice=net_ngspice, net_ratio=ratio,
                                net_cpu=cpu_ours, net_ngspice_cpu=cpu_ngspice, cpu_ratio=cpu_ratio)
                print(f"| {name} | {analysis} | {figures['ours']:.3f} | "
                      f"{figures.get('ngspice', float('nan')):.3f} | {net_ours:.3f} | "
                      f"{net_ngspice:.3f} | {ratio:.1f} | {cpu_ours:.3f} / {cpu_ngspice:.3f} | "
                      f"{cpu_ratio:.1f} | {figures['rss_mib']:.0f} / "
                      f"{figures.get('ngspice_rss_mib', float('nan')):.0f} |", flush=True)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"repeats": args.repeats, "rows": rows}, indent=1) + "\n")
    if args.plot:
        plot(rows, Path(args.plot))
    return 0


def plot(rows: list[dict], path: Path) -> None:
    """Net time against size (sections or channels) for both engines, one panel per family."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, family, label in ((axes[0], "ladder", "RC ladder sections"),
                              (axes[1], "board", "slip board channels")):
        for analysis, marker in (("op", "o"), ("ac", "s"), ("tran", "^")):
            picked = [r for r in rows if r["workload"].startswith(family) and r["analysis"] == analysis
                      and "net_ours" in r]
            if not picked:
                continue
            sizes = [int(r["workload"][len(family):]) for r in picked]
            for key, style, engine in (("net_cpu", "-", "circuitlab"), ("net_ngspice_cpu", "--", "ngspice")):
                values = [max(r[key], 1e-3) for r in picked]
                ax.loglog(sizes, values, style, marker=marker, label=f"{engine} {analysis}")
        ax.set_xlabel(label)
        ax.set_ylabel("net CPU time (s), minus the one-resistor run")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    figure.suptitle("circuitlab (sparse MNA) and ngspice 39: CPU of the whole process minus the "
                    "one-resistor run, medians")
    figure.tight_layout()
    figure.savefig(path, dpi=110)


if __name__ == "__main__":
    raise SystemExit(main())
