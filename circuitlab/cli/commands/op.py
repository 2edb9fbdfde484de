"""``circuitlab op NETLIST [--json]``: DC operating point."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("netlist", help="SPICE netlist file")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--engine", choices=("builtin", "ngspice"), default="builtin")


def run(args: argparse.Namespace) -> int:
    from circuitlab.netlist.circuit import Circuit

    from circuitlab.analysis.op import operating_point

    point = operating_point(Circuit.from_spice(args.netlist), engine=args.engine)
    if args.json:
        print(point.to_json())
        return 0
    import sys

    from circuitlab.values import format_engineering

    lines = [f"v({node}) = {format_engineering(value, 'V', digits=6)}" for node, value in point.voltages.items()]
    lines += [f"i({element}) = {format_engineering(value, 'A', digits=6)}"
              for element, value in point.currents.items()]
    if lines:  # one write: on an unbuffered stdout a print per node is a system call per node
        sys.stdout.write("\n".join(lines) + "\n")
    if point.note:  # which DC convergence aid was needed (stderr: stdout stays the values)
        print(f"note: {point.note}", file=sys.stderr)
    return 0
