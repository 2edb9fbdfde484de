"""In-process phases of a large linear netlist: reading, flattening, MNA assembly and ``op``.

An RC ladder of N sections (``R_i n_{i-1} n_i 1k``, ``C_i n_i 0 1n``, driven by ``V1``) is written
to a temporary file and timed phase by phase in this process, after one untimed round: reading
(:func:`circuitlab.netlist.circuit.read_spice`), flattening
(:func:`circuitlab.analysis.linear.prepare`), the MNA assembly
(:func:`circuitlab.analysis.mna.assemble`) and a whole :func:`circuitlab.analysis.op.operating_point`
of the read circuit.  Medians of ``--repeats`` rounds.  The same script runs against another
checkout with ``PYTHONPATH=OTHER python benchmarks/bench_netlist_phases.py``, for a comparison of
two versions on the same machine state.

Usage (from the repository root)::

    python benchmarks/bench_netlist_phases.py --sections 2000 20000 --repeats 5
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path


def ladder(sections: int) -> str:
    """The netlist text of an RC ladder of ``sections`` sections."""
    lines = [f"* RC ladder, {sections} sections", "V1 n0 0 dc 1 ac 1"]
    for index in range(1, sections + 1):
        lines += [f"R{index} n{index - 1} n{index} 1k", f"C{index} n{index} 0 1n"]
    return "\n".join(lines) + "\n.end\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sections", type=int, nargs="*", default=[2000, 20000])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    import circuitlab
    from circuitlab.analysis.linear import prepare
    from circuitlab.analysis.mna import assemble
    from circuitlab.analysis.op import operating_point
    from circuitlab.netlist.circuit import read_spice

    print(f"circuitlab from {Path(circuitlab.__file__).parent}")
    print("| sections | read ms | flatten ms | assemble ms | op of the read circuit ms |")
    print("|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as folder:
        for sections in args.sections:
            path = Path(folder) / f"ladder{sections}.cir"
            path.write_text(ladder(sections), encoding="utf-8")
            rounds = []
            for _ in range(args.repeats + 1):  # the first round is untimed
                start = time.perf_counter()
                circuit = read_spice(path)
                read = time.perf_counter()
                flat = prepare(circuit)
                flattened = time.perf_counter()
                assemble(flat, sparse=None)
                assembled = time.perf_counter()
                operating_point(circuit)
                solved = time.perf_counter()
                rounds.append((read - start, flattened - read, assembled - flattened, solved - assembled))
            medians = [1e3 * statistics.median(column) for column in zip(*rounds[1:])]
            print(f"| {sections:,} | " + " | ".join(f"{value:.1f}" for value in medians) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
