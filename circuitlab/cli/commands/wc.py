"""``circuitlab wc NETLIST_OR_DESIGN --node OUT --freq F --tol R*=1% ...``: worst-case analysis.

Prints the sensitivities of the metric to every toleranced element —
``dM/d ln x`` in the metric's unit and the *normalized* sensitivity, whose
definition is printed above the table: ``d ln|H| / d ln x`` for a gain in dB
(``gain_db``, ``peak_db``), ``d phase / d ln x`` in radians for ``phase_deg``,
``d ln M / d ln x`` for ``f3db``, ``f_peak``, ``f0``, ``zeta`` and ``dc_v`` —
then the linear extreme-value bounds, the corner analysis (all ``2^k``
corners when ``k <= 12``), the first-order ±3 sigma band and, with ``--mc N``,
the Monte Carlo extremes for comparison.  ``--json``: the last stdout line is
a JSON object (``nominal``, ``sensitivities``, ``eva``, ``corners``, ``linear``
and ``monte_carlo``).  Netlist, design folders and tolerance options are as
for ``circuitlab mc``.
"""

from __future__ import annotations

import argparse

from circuitlab.cli.commands.mc import add_common_arguments


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_common_arguments(parser)
    parser.add_argument("--mc", type=int, default=0, metavar="N",
                        help="also run N Monte Carlo samples and compare (default: none)")
    parser.add_argument("--seed", type=int, help="seed of the Monte Carlo comparison")
    parser.add_argument("--step", type=float, default=1e-4,
                        help="relative step of the numeric sensitivities (default 1e-4)")
    parser.add_argument("--symbolic", action="store_true",
                        help="symbolic sensitivities (gain_db/phase_deg; symbolic transfer function)")


def run(args: argparse.Namespace) -> int:
    from circuitlab.cli.commands.mc import build_metric, load_problem
    from circuitlab.errors import CircuitlabError
    from circuitlab.tolerance.worstcase import worst_case

    if args.mc < 0:
        raise CircuitlabError(f"--mc must be >= 0 samples (got {args.mc})")
    circuit, node, tolerances, _inputs = load_problem(args)
    metric = build_metric(args, node)
    result = worst_case(circuit, tolerances, metric, step=args.step,
                        sensitivity_method="symbolic" if args.symbolic else "numeric",
                        method=args.method, monte_carlo=args.mc or None, seed=args.seed,
                        ideal_opamps=args.ideal_opamps)
    if args.json:
        print(result.to_json())
    else:
        print(result.table())
    return 0
