"""``circuitlab tf NETLIST --node OUT [--symbolic] [--ideal-opamps] [--json]``.

Prints the transfer function from the netlist's AC source (or ``--source``) to
``V(OUT)`` (or ``V(OUT) - V(REFERENCE)``), per unit of the source.  With
``--symbolic`` every element value is its own symbol named after its designator
(subcircuit internals ``X1.R2`` become ``X1_R2``; library op-amps bring
``A0_X1`` and ``GBW_X1``).  A circuit with diodes gets the transfer function
of its small-signal circuit at the DC operating point, as ``circuitlab ac``
computes it (a ``note:`` line says so; ``--symbolic`` refuses such a circuit).

With ``--json`` the last line of standard output is a JSON object with
``"expression"`` (Python-syntax text in ``s`` and the designator symbols),
``"symbols"`` (every name the text may contain, ``"s"`` first),
``"designators"`` (designator -> symbol name), ``"notes"`` and, for a numeric
result, ``"num"`` and ``"den"`` (descending powers of ``s``, denominator
monic).  Designators such as ``E``, ``I``, ``re`` or ``gamma`` are sympy names,
so parse the expression with the symbols bound, not with a plain
``sympy.sympify``::

    sympy.parse_expr(data["expression"], local_dict={n: sympy.Symbol(n) for n in data["symbols"]})
"""

from __future__ import annotations

import argparse

EPILOG = """\
JSON (--json, last line): "expression", "numerator", "denominator" are Python-syntax
text in s and the element symbols; "symbols" lists every name they may contain ("s"
first); "designators" maps designators to symbol names; "notes" says e.g. that diodes
were linearized at the DC operating point; numeric results add "num", "den", "poles",
"zeros".  Designators such as E, I, S, N, re, rf, Ci, beta are sympy names: parse with
  sympy.parse_expr(expr, local_dict={n: sympy.Symbol(n) for n in symbols})
not with a plain sympy.sympify.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the options of ``circuitlab tf``."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = EPILOG
    parser.add_argument("netlist", help="SPICE netlist file")
    parser.add_argument("--node", required=True, help="output node")
    parser.add_argument("--reference", help="reference node (default ground)")
    parser.add_argument("--source", help="input source (default: the netlist's AC source)")
    parser.add_argument("--symbolic", action="store_true",
                        help="every element value is a symbol named after its designator "
                             "(linear circuits only)")
    parser.add_argument("--ideal-opamps", action="store_true",
                        help="take the ideal (nullor) limit of the library op-amps")
    parser.add_argument("--json", action="store_true",
                        help="also print a JSON object as the last line of output (see below)")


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
