"""``circuitlab netlist NETLIST``: print the normalized netlist."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("netlist", help="SPICE netlist file")


def run(args: argparse.Namespace) -> int:
    from circuitlab.netlist.circuit import Circuit

    circuit = Circuit.from_spice(args.netlist)
    circuit.flatten()  # validate topology too
    print(circuit.to_spice(), end="")
    return 0
