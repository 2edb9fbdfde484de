"""AC sweep of the slip stage (301 points) in circuitlab and ngspice, and CLI start-up time.

Run from the repository root:

    python benchmarks/bench_ac.py [--repeats 15]

Measures, repetitions interleaved, medians reported:

1. builtin in process: ``ac_analysis(circuit, node="out")`` on an already parsed circuit
   (1 Hz - 1 MHz, 50 points/decade = 301 points), and parse + flatten + solve;
2. builtin whole process: ``python -m circuitlab ac slip_stage.cir --node out -o out.csv``;
3. ngspice whole process: ``ngspice -b -n slip_stage.cir`` (the netlist's own control block:
   ``ac dec 50 1 1e6`` and ``wrdata`` of the 301 complex values);
4. ``python -m circuitlab ac ... --engine ngspice`` whole process;
5. ``python -m circuitlab --help`` start-up, next to ``python -c pass`` and ``import numpy``.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
NETLIST = ROOT / "tests" / "data" / "slip_stage.cir"


def wall(command: list[str], cwd: Path) -> float:
    start = time.perf_counter()
    subprocess.run(command, cwd=cwd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()

    import numpy as np

    from circuitlab.analysis.ac import ac_analysis
    from circuitlab.netlist.circuit import Circuit

    circuit = Circuit.from_spice(NETLIST)
    result = ac_analysis(circuit, node="out")
    assert result.frequency.size == 301
    gain = float(ac_analysis(circuit, node="out", frequencies=[1e4]).magnitude_db[0])

    have_ngspice = shutil.which("ngspice") is not None
    times: dict[str, list[float]] = {k: [] for k in (
        "solve", "parse_solve", "cli_builtin", "ngspice", "cli_ngspice", "help", "python", "numpy")}
    with tempfile.TemporaryDirectory() as folder:
        work = Path(folder)
        shutil.copy(NETLIST, work / NETLIST.name)
        python = sys.executable
        for _ in range(args.repeats):
            start = time.perf_counter()
            ac_analysis(circuit, node="out")
            times["solve"].append(time.perf_counter() - start)
            start = time.perf_counter()
            ac_analysis(Circuit.from_spice(NETLIST), node="out")
            times["parse_solve"].append(time.perf_counter() - start)
            times["cli_builtin"].append(wall([python, "-m", "circuitlab", "ac", str(NETLIST), "--node",
                                              "out", "-o", str(work / "out.csv")], ROOT))
            if have_ngspice:
                times["ngspice"].append(wall(["ngspice", "-b", "-n", NETLIST.name], work))
                times["cli_ngspice"].append(wall([python, "-m", "circuitlab", "ac", str(NETLIST), "--node",
                                                  "out", "--engine", "ngspice", "-o", str(work / "ng.csv")],
                                                 ROOT))
            times["help"].append(wall([python, "-m", "circuitlab", "--help"], ROOT))
            times["python"].append(wall([python, "-c", "pass"], ROOT))
            times["numpy"].append(wall([python, "-c", "import numpy"], ROOT))
        if have_ngspice:
            table = np.loadtxt(work / "slip_stage.ngspice.txt", skiprows=1)
            reference = table[:, 1] + 1j * table[:, 2]
            ours = np.loadtxt(work / "out.csv", delimiter=",", skiprows=1)
            difference_db = np.max(np.abs(ours[:, 1] - 20 * np.log10(np.abs(reference))))
        else:
            difference_db = float("nan")

    median = {k: statistics.median(v) if v else float("nan") for k, v in times.items()}
    print(f"slip stage AC, 301 points, |H(10 kHz)| = {gain:.3f} dB; medians of {args.repeats}")
    print(f"  builtin in process, solve only        {median['solve'] * 1e3:8.2f} ms")
    print(f"  builtin in process, parse + solve     {median['parse_solve'] * 1e3:8.2f} ms")
    print(f"  builtin whole process (circuitlab ac) {median['cli_builtin'] * 1e3:8.1f} ms")
    print(f"  ngspice whole process (ngspice -b)    {median['ngspice'] * 1e3:8.1f} ms")
    print(f"  circuitlab ac --engine ngspice        {median['cli_ngspice'] * 1e3:8.1f} ms")
    print(f"  ratio builtin whole process / ngspice {median['cli_builtin'] / median['ngspice']:8.2f}")
    print(f"  ratio builtin in process / ngspice    {median['parse_solve'] / median['ngspice']:8.3f}")
    print(f"  CSV vs ngspice: max |delta mag|       {difference_db:.2e} dB")
    print("start-up")
    print(f"  circuitlab --help                     {median['help'] * 1e3:8.1f} ms")
    print(f"  python -c pass                        {median['python'] * 1e3:8.1f} ms")
    print(f"  python -c 'import numpy'              {median['numpy'] * 1e3:8.1f} ms")


if __name__ == "__main__":
    main()
