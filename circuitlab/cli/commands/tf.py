"""``circuitlab tf NETLIST --node OUT [--symbolic] [--ideal-opamps] [--json]``.

Prints the transfer function from the netlist's AC source (or ``--source``) to
``V(OUT)`` (or ``V(OUT) - V(REFERENCE)``), per unit of the source.  With
``--symbolic`` every element value is its own symbol named after its designator
(subcircuit internals ``X1.R2`` become ``X1_R2``; library op-amps bring
``A0_X1`` and ``GBW_X1``).  With ``--json`` the last line of standard output is
a JSON object with at least ``"expression"`` (sympy-parsable text in ``s`` and
the designator symbols) and, for a numeric result, ``"num"`` and ``"den"``
(descending powers of ``s``, denominator monic).
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the options of ``circuitlab tf``."""
    parser.add_argument("netlist", help="SPICE netlist file")
    parser.add_argument("--node", required=True, help="output node")
    parser.add_argument("--reference", help="reference node (default ground)")
    parser.add_argument("--source", help="input source (default: the netlist's AC source)")
    parser.add_argument("--symbolic", action="store_true",
                        help="every element value is a symbol named after its designator")
    parser.add_argument("--ideal-opamps", action="store_true",
                        help="take the ideal (nullor) limit of the library op-amps")
    parser.add_argument("--json", action="store_true",
                        help="also print a JSON object as the last line of output")


def run(args: argparse.Namespace) -> int:
    """Compute and print the transfer function; return the exit status."""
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
