"""Benchmark: symbolic transfer functions, circuitlab vs Lcapy 1.26 (measured in the same run).

Cases (every R and C a symbol):

* RC ladders of 4, 6, 8 (and 12) sections, ``V(out)/V1``;
* the slip stage (thesis sec. 4.4.2, eqs. 4.13-4.19, ``../shared/reference/ngspice/slip_ac.cir``):
  circuitlab with single-pole library op-amps (symbols ``A0``, ``GBW``) and the
  ideal limit taken with ``limit_ideal()``; Lcapy with its ``opamp`` VCVS of
  finite gain ``A`` and ``limit(A, oo)`` (Lcapy's op-amp has no GBW, so its
  problem is the smaller one); plus ``slip_ac.cir`` as written (op-amps as
  subcircuits, 16 symbols) for circuitlab only.

Measured per case: circuitlab in-process time (parse + transfer function),
whole-process wall time of ``python -m circuitlab tf FILE --node out --symbolic``
(Python start-up and imports included), Lcapy's ``Circuit(...).transfer(...)``
time in a fresh process (import timed separately) and that process's wall time.
Medians over ``--repeat`` runs; Lcapy runs that exceed ``--lcapy-timeout`` are
reported as timed out and the reference figure of
``../shared/spec/reference-values.md`` is quoted, labelled as such.

Usage::

    python benchmarks/bench_symbolic.py                 # full run (Lcapy n=8 takes ~100 s)
    python benchmarks/bench_symbolic.py --quick         # no Lcapy n = 8, 3 repeats
    python benchmarks/bench_symbolic.py --json out.json
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run from a checkout without installing
    sys.path.insert(0, str(ROOT))
SHARED = ROOT.parent / "shared"
SLIP = SHARED / "reference" / "ngspice" / "slip_ac.cir"
#: Lcapy 1.26 reference figures (reference-values.md), quoted when a run is skipped or times out
LCAPY_REFERENCE = {"ladder4": 0.61, "ladder6": 7.3, "ladder8": 94.0, "slip": 1.18}


def ladder_netlist(sections: int) -> str:
    lines = [f"rc ladder, {sections} sections", "V1 in 0 ac 1"]
    previous = "in"
    for k in range(1, sections + 1):
        node = "out" if k == sections else f"n{k}"
        lines += [f"R{k} {previous} {node} 1k", f"C{k} {node} 0 10n"]
        previous = node
    return "\n".join(lines) + "\n.end\n"


def lcapy_ladder(sections: int) -> str:
    lines = ["V1 in 0"]
    previous = "in"
    for k in range(1, sections + 1):
        node = "out" if k == sections else f"n{k}"
        lines += [f"R{k} {previous} {node}", f"C{k} {node} 0"]
        previous = node
    return "\n".join(lines)


LCAPY_SLIP = """C1 in n1
R1 n1 0
E1 o1 0 opamp n1 fb A1
R4 fb 0
R5 o1 fb
C2 o1 a
C3 a b
R2 a out
R3 b 0
E2 out 0 opamp b out A2"""

LCAPY_SCRIPT = textwrap.dedent('''
    import json, sys, time
    start = time.perf_counter()
    import lcapy
    imported = time.perf_counter()
    netlist, limits = json.loads(sys.argv[1])
    circuit = lcapy.Circuit(netlist)
    h = circuit.transfer("in", 0, "out", 0)
    for name in limits:
        h = h.limit(name, lcapy.oo)
    str(h)
    done = time.perf_counter()
    print(json.dumps({"import": imported - start, "transfer": done - imported}))
''')


def library_slip() -> str:
    text = re.sub(r"\.subckt.*?\.ends\n", "", SLIP.read_text(), flags=re.S)
    return text.replace(" opamp\n", " OPAMP_1POLE\n")


def median(values: list[float]) -> float:
    return statistics.median(values)


def circuitlab_in_process(path: Path, repeat: int, *, limit: bool) -> tuple[float, float, int]:
    """Median (parse + transfer function [+ limit], determinant kernel alone) and term count."""
    from circuitlab.netlist.circuit import Circuit
    from circuitlab.symbolic.determinant import transfer_factors
    from circuitlab.symbolic.mna import build_mna, element_values
    from circuitlab.symbolic.transfer import transfer_function

    times, kernel = [], []
    terms = 0
    for _ in range(repeat):
        start = time.perf_counter()
        result = transfer_function(Circuit.from_spice(path), node="out", symbolic=True)
        if limit:
            result = result.limit_ideal()
        times.append(time.perf_counter() - start)
        terms = len(result.ring_denominator)
        flat = Circuit.from_spice(path).flatten()
        mna = build_mna(flat, element_values(flat, symbolic=True, ideal_opamps=False))
        source = result.source
        start = time.perf_counter()
        transfer_factors(mna.entries, mna.size, mna.excitation(source), mna.selector("out"), mna.ring)
        kernel.append(time.perf_counter() - start)
    return median(times), median(kernel), terms


def whole_process(arguments: list[str], repeat: int) -> float:
    environment = dict(os.environ)
    environment["PYTHONPATH"] = str(ROOT) + os.pathsep + environment.get("PYTHONPATH", "")
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        completed = subprocess.run([sys.executable, "-m", "circuitlab", *arguments],
                                   capture_output=True, text=True, env=environment, timeout=600)
        times.append(time.perf_counter() - start)
        if completed.returncode != 0:
            raise RuntimeError(f"circuitlab {' '.join(arguments)} failed: {completed.stderr.strip()}")
    return median(times)


def lcapy_run(netlist: str, limits: list[str], repeat: int, timeout: float,
              script: Path) -> dict | None:
    transfers, imports, walls = [], [], []
    for _ in range(repeat):
        start = time.perf_counter()
        try:
            completed = subprocess.run([sys.executable, str(script), json.dumps([netlist, limits])],
                                       capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            return None
        walls.append(time.perf_counter() - start)
        if completed.returncode != 0:
            raise RuntimeError(f"lcapy failed: {completed.stderr.strip()[-500:]}")
        data = json.loads(completed.stdout.strip().splitlines()[-1])
        transfers.append(data["transfer"])
        imports.append(data["import"])
    return {"transfer": median(transfers), "import": median(imports), "wall": median(walls)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs per measurement (median)")
    parser.add_argument("--lcapy-repeat", type=int, default=3, help="Lcapy runs per case (n=8: 1)")
    parser.add_argument("--lcapy-timeout", type=float, default=150.0, help="seconds per Lcapy run")
    parser.add_argument("--sizes", type=int, nargs="+", default=[4, 6, 8, 12])
    parser.add_argument("--skip-lcapy", action="store_true", help="circuitlab only")
    parser.add_argument("--quick", action="store_true", help="3 repeats, no Lcapy for n >= 8")
    parser.add_argument("--json", type=Path, help="also write the figures here")
    args = parser.parse_args(argv)
    if args.quick:
        args.repeat = min(args.repeat, 3)
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        folder_path = Path(folder)
        script = folder_path / "lcapy_case.py"
        script.write_text(LCAPY_SCRIPT)
        cases = []
        for n in args.sizes:
            path = folder_path / f"ladder{n}.cir"
            path.write_text(ladder_netlist(n))
            cases.append((f"ladder{n}", f"RC ladder, {n} sections", path, False,
                          lcapy_ladder(n) if n <= 8 else None, []))
        slip_path = folder_path / "slip_1pole.cir"
        slip_path.write_text(library_slip())
        cases.append(("slip", "slip stage, 1-pole op-amps, then ideal limit", slip_path, True,
                      LCAPY_SLIP, ["A1", "A2"]))
        cases.append(("slip_ac", "slip_ac.cir as written (subckt op-amps)", SLIP, False, None, []))
        for key, label, path, limit, lcapy_netlist, lcapy_limits in cases:
            print(f"[bench] {label} ...", file=sys.stderr, flush=True)
            inside, kernel, terms = circuitlab_in_process(path, args.repeat, limit=limit)
            command = ["tf", str(path), "--node", "out", "--symbolic"]
            wall = whole_process(command, args.repeat)
            row = {"case": key, "label": label, "terms": terms, "circuitlab_s": inside,
                   "determinant_s": kernel,
                   "circuitlab_process_s": wall, "lcapy": None, "lcapy_reference_s": None}
            skip = args.skip_lcapy or lcapy_netlist is None or (args.quick and key == "ladder8")
            if not skip:
                repeat = 1 if key == "ladder8" else args.lcapy_repeat
                print(f"[bench]   lcapy ({repeat} run(s), timeout {args.lcapy_timeout:g} s) ...",
                      file=sys.stderr, flush=True)
                row["lcapy"] = lcapy_run(lcapy_netlist, lcapy_limits, repeat, args.lcapy_timeout, script)
            if row["lcapy"] is None and key in LCAPY_REFERENCE:
                row["lcapy_reference_s"] = LCAPY_REFERENCE[key]
            rows.append(row)
        help_wall = whole_process(["--help"], args.repeat)
    print()
    print("| case | denominator terms | determinant kernel | circuitlab in-process "
          "| `circuitlab tf --symbolic` process | Lcapy transfer (+ import) | Lcapy process "
          "| ratio in-process | ratio process |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for row in rows:
        lcapy = row["lcapy"]
        if lcapy:
            transfer = f"{lcapy['transfer']:.3g} s (+{lcapy['import']:.2f} s)"
            process = f"{lcapy['wall']:.3g} s"
            ratio = f"{lcapy['transfer'] / row['circuitlab_s']:.0f}x"
            ratio_process = f"{lcapy['wall'] / row['circuitlab_process_s']:.1f}x"
        elif row["lcapy_reference_s"] is not None:
            transfer = f"not run; reference {row['lcapy_reference_s']:g} s"
            process = "-"
            ratio = f"~{row['lcapy_reference_s'] / row['circuitlab_s']:.0f}x (vs reference)"
            ratio_process = "-"
        else:
            transfer = process = ratio = ratio_process = "-"
        print(f"| {row['label']} | {row['terms']:,} | {row['determinant_s'] * 1e3:.1f} ms | "
              f"{row['circuitlab_s'] * 1e3:.1f} ms | "
              f"{row['circuitlab_process_s']:.2f} s | {transfer} | {process} | {ratio} | {ratio_process} |")
    print(f"\n`circuitlab --help` (python -m circuitlab --help): {help_wall * 1e3:.0f} ms (median of {args.repeat})")
    if args.json:
        args.json.write_text(json.dumps({"rows": rows, "help_s": help_wall, "repeat": args.repeat},
                                        indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
