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

Limits: ``--lower``/``--upper``, or for a design folder the ``[spec]`` target
that measures the metric (as ``circuitlab mc``: its definition is used and the
line named).  Each analysis' range is then judged against them, and with
``--mc N`` the yield (Wilson interval), Cpk and failure drivers are printed
(``limits`` in ``--json``).
"""

from __future__ import annotations

import argparse

from circuitlab.cli.commands.mc import add_common_arguments
from circuitlab.cli.numbers import count
from circuitlab.cli.scheduler import add_scheduler_argument, scheduler_client


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_common_arguments(parser)
    parser.add_argument("--mc", type=count, default=0, metavar="N",
                        help="also run N Monte Carlo samples and compare (default: none)")
    parser.add_argument("--seed", type=int, help="seed of the Monte Carlo comparison")
    parser.add_argument("--lower", type=float,
                        help="lower specification limit: verdict of every analysis, yield with --mc "
                             "(overrides the design's [spec] limits)")
    parser.add_argument("--upper", type=float,
                        help="upper specification limit (as --lower)")
    parser.add_argument("--step", type=float, default=1e-4,
                        help="relative step of the numeric sensitivities (default 1e-4)")
    parser.add_argument("--symbolic", action="store_true",
                        help="symbolic sensitivities (gain_db/phase_deg; symbolic transfer function)")
    add_scheduler_argument(parser)


def run(args: argparse.Namespace) -> int:
    import json

    from circuitlab.cli.commands.mc import build_metric, load_problem, resolve_limits, spec_lines
    from circuitlab.errors import CircuitlabError
    from circuitlab.tolerance.montecarlo import monte_carlo
    from circuitlab.tolerance.worstcase import worst_case

    if args.mc < 0:
        raise CircuitlabError(f"--mc must be >= 0 samples (got {args.mc})")
    if args.mc:
        from circuitlab.cli.commands.mc import check_job_size

        check_job_size(args.mc)
    problem = load_problem(args)
    circuit, tolerances = problem.circuit, problem.tolerances
    choice = resolve_limits(args, problem.design, build_metric(args, problem.node), dict(problem.settings))
    metric, ideal_opamps = choice.metric, choice.ideal_opamps
    samples = None
    with scheduler_client(args) as client:  # one connection for the Monte Carlo and the corners
        if args.mc:
            samples = monte_carlo(circuit, tolerances, metric, n=args.mc, seed=args.seed, method=args.method,
                                  ideal_opamps=ideal_opamps, limits=choice.limits, client=client)
        result = worst_case(circuit, tolerances, metric, step=args.step,
                            sensitivity_method="symbolic" if args.symbolic else "numeric",
                            method=args.method, monte_carlo=samples, ideal_opamps=ideal_opamps,
                            client=client)
    choice = choice.checked(result.nominal_value)
    spec, limits, notes = choice.spec, choice.limits, list(choice.notes)
    verdicts = result.verdicts(*limits, samples=samples) if limits is not None else None
    if args.json:
        data = result.to_dict()
        if spec is not None:
            data["spec"] = spec.to_dict()
        if notes:
            data["spec_notes"] = notes
        if verdicts is not None:
            data["limits"] = verdicts
        print(json.dumps(data))
    else:
        print(result.table())
        for note in notes:
            print(note)
        if spec is not None:
            print("\n".join(spec_lines(spec, result.nominal_value)))
        if verdicts is not None:
            if spec is None:
                print(f"limits [{_bound(limits[0], '-inf')}, {_bound(limits[1], '+inf')}]")
            for name in ("extreme_value", "corners", "linear_3sigma", "monte_carlo_range"):
                if name in verdicts:
                    print(f"  {name.replace('_', ' '):<22} {verdicts[name]}")
            if samples is not None:
                print("  " + samples.yield_analysis(lower=limits[0], upper=limits[1]).table()
                      .replace("\n", "\n  "))
    return 0


def _bound(value, infinite: str) -> str:
    return infinite if value is None else f"{value:.6g}"
