"""``circuitlab tf NETLIST --node OUT [--symbolic] [--ideal-opamps] [--json]``."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("netlist", help="SPICE netlist file")
    parser.add_argument("--node", required=True, help="output node")
    parser.add_argument("--reference", help="reference node (default ground)")
    parser.add_argument("--source", help="input source (default: the netlist's AC source)")
    parser.add_argument("--symbolic", action="store_true",
                        help="every element value is a symbol named after its designator")
    parser.add_argument("--ideal-opamps", action="store_true", help="take the ideal op-amp limit")
    parser.add_argument("--json", action="store_true", help="last stdout line is a JSON object")


def run(args: argparse.Namespace) -> int:
    import json

    from circuitlab.netlist.circuit import Circuit
    from circuitlab.symbolic.transfer import transfer_function

    circuit = Circuit.from_spice(args.netlist)
    result = transfer_function(circuit, node=args.node, reference=args.reference,
                               source=args.source, symbolic=args.symbolic,
                               ideal_opamps=args.ideal_opamps)
    print(result.pretty())
    if args.json:
        print(json.dumps(result.to_dict()))
    return 0
