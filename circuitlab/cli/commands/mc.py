"""``circuitlab mc NETLIST_OR_DESIGN --node OUT --freq F --tol R*=1% ...``: tolerance Monte Carlo.

Evaluates a metric (default: the gain in dB of V(OUT) at F) for ``--n``
sampled sets of part values.  With ``--json`` the last stdout line is a JSON
object with at least ``n``, ``mean``, ``std`` and ``seed`` (plus ``min``,
``max``, ``percentiles`` and, with ``--lower``/``--upper``, ``yield``).

A design folder (``designs/<name>/`` holding ``design.toml``) may be given
instead of a netlist.  It is loaded and validated by
:func:`circuitlab.design.load_design`, the loader every design command uses:
the netlist is ``[design] netlist``, the default output node ``[io] output``,
and each part's tolerance is :meth:`~circuitlab.design.Design.tolerance_of`
(distribution and sigmas as declared there; ``--dist`` and ``--sigmas`` apply
to ``--tol`` entries only).  ``--tol`` entries replace everything the
design says about the elements or ``.param`` they match (own tolerance,
reel, network, temperature coefficient).

Correlated parts, from design.toml or ``--tol``: ``common=3%`` (a
deviation all matched parts share: one reel), ``ratio=0.05%`` (a matched
network; ``common`` is then its absolute tolerance) and ``tc=-750ppm`` (a
shared temperature coefficient over ``--temperature T_MIN:T_MAX`` or the
design's ``[tolerances] temperature``)::

    circuitlab mc slip_ac.cir --node out --freq 10k --tol 'R*=1%' \
        --tol 'C*=5%,common=3%,tc=-750ppm' --temperature -20:60 --n 100000 --seed 1
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from circuitlab.cli.numbers import count, quantity
from circuitlab.cli.commands.mc_metrics import build_metric, resolve_limits  # noqa: F401 (wc, mc_channels)
from circuitlab.cli.scheduler import add_scheduler_argument, scheduler_client

METRICS = ("gain_db", "phase_deg", "peak_db", "f_peak", "f3db", "f0", "zeta", "dc_v", "attenuation_db")


def add_common_arguments(parser: argparse.ArgumentParser) -> None:
    """Options shared by ``mc`` and ``wc``."""
    parser.add_argument("netlist", metavar="NETLIST_OR_DESIGN",
                        help="SPICE netlist, or a design folder / design.toml")
    parser.add_argument("--node", help="output node (default: [io] output of a design)")
    parser.add_argument("--reference", help="reference node of the output (default ground)")
    parser.add_argument("--source", help="excite only this source (default: the netlist's AC sources)")
    parser.add_argument("--freq", help="frequency of gain_db/phase_deg (e.g. 10k); pole-pair hint for f0/zeta")
    parser.add_argument("--metric", default="gain_db", choices=METRICS,
                        help="metric (default gain_db; dc_v: DC value of V(node))")
    parser.add_argument("--at", action="append", default=[], metavar="NAME=VALUE",
                        help="set an element or .param first (e.g. F=0.2 for the FSR force); repeatable")
    parser.add_argument("--tol", action="append", default=[], metavar="NAME=PCT%[,KEY=VALUE...]",
                        help="tolerance of an element, pattern (R*, X1.R2), list (R2,R3) or .param; "
                             "repeatable. Correlated parts: common=3%% (one reel: a deviation all matched "
                             "parts share), ratio=0.05%% (matched network: replaces their own tolerance; "
                             "common= is then its absolute tolerance), tc=-750ppm (shared temperature "
                             "coefficient per K, needs --temperature T_MIN:T_MAX); dist=, sigmas= per entry. "
                             "E.g. --tol 'C*=5%%,common=3%%,tc=-750ppm' --tol 'R2,R3=ratio=0.05%%,common=1%%'")
    parser.add_argument("--temperature", type=temperature_range, metavar="T_MIN:T_MAX",
                        help="board temperature range in °C for temperature coefficients (tc=), drawn "
                             "uniformly per sample (e.g. --temperature -20:60; overrides a design's "
                             "[tolerances] temperature)")
    parser.add_argument("--dist", default="gauss", choices=("gauss", "uniform", "truncated_gauss", "lognormal"),
                        help="distribution of --tol entries (default gauss; lognormal: ln(value) normal, "
                             "within value/(1+tol)..value*(1+tol) at --sigmas, positive at any width; "
                             "uniform and truncated_gauss must stay below 100 %%)")
    parser.add_argument("--sigmas", type=float, default=3.0,
                        help="a Gaussian or lognormal tolerance spans this many sigma (default 3)")
    parser.add_argument("--fstart", type=quantity,
                        help="search band start for f3db/peak (Hz; default 1, or a design corner spec's 1 Hz)")
    parser.add_argument("--fstop", type=quantity,
                        help="search band stop for f3db/peak (Hz; default 1e6, or a design corner spec's 10 MHz)")
    parser.add_argument("--ppd", type=int, default=20, help="search grid points per decade (default 20)")
    parser.add_argument("--edge", choices=("first", "last"),
                        help="f3db: first (lowest) or last crossing (default: the edge of the design's "
                             "corner spec, else first)")
    parser.add_argument("--reference-db", type=float,
                        help="f3db: reference level in dB (default: each sample's DC gain when it passes DC, "
                             "else its peak)")
    parser.add_argument("--drop-db", type=float, default=10 * math.log10(2.0),
                        help="f3db: distance below the reference (default 10 log10 2 = 3.0103 dB)")
    parser.add_argument("--method", choices=("auto", "rational", "mna"), default="auto",
                        help="evaluator (default auto: rational if it validates against MNA)")
    parser.add_argument("--ideal-opamps", action="store_true", help="replace op-amps by ideal ones")
    parser.add_argument("--spec", action=argparse.BooleanOptionalAction, default=True,
                        help="with a design folder and no --lower/--upper: judge the metric against the "
                             "design's [spec] target that measures it (gain_db at its at_hz, f3db against a "
                             "corner, f0/zeta against a pole pair, dc_v against a dc target at the --at "
                             "values), measured with that target's definition (e.g. 3 dB below the "
                             "ideal-op-amp peak, ideal op-amps) and say which line was used (default on; "
                             "--no-spec turns it off)")
    parser.add_argument("--json", action="store_true", help="print a JSON summary as the last line")


def temperature_range(text: str) -> tuple[float, float]:
    """``"-20:60"`` (or ``"-20,60"``) as ``(-20.0, 60.0)`` °C; argparse reports a bad one in one line."""
    parts = text.replace(",", ":").split(":")
    try:
        low, high = (float(part) for part in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected T_MIN:T_MAX in °C (e.g. -20:60), got {text!r}") from None
    if not (math.isfinite(low) and math.isfinite(high) and low <= high):
        raise argparse.ArgumentTypeError(f"expected T_MIN <= T_MAX, finite (got {text!r})")
    return low, high


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_common_arguments(parser)
    parser.add_argument("--n", type=count, default=10000,
                        help="number of samples (default 10000; e.g. 1e6; the samples must fit the "
                             "'memory' budget, CIRCUITLAB_MAX_MEMORY)")
    parser.add_argument("--seed", type=int, help="random seed (default: fresh, reported)")
    parser.add_argument("--lower", type=float,
                        help="lower specification limit (yield; overrides the design's [spec] limits)")
    parser.add_argument("--upper", type=float,
                        help="upper specification limit (yield; overrides the design's [spec] limits)")
    parser.add_argument("--workers", type=count, default=1,
                        help="worker processes (default 1; at most the 'workers' budget, CIRCUITLAB_MAX_WORKERS)")
    add_scheduler_argument(parser)
    parser.add_argument("--chunk-size", type=count,
                        help="samples per task (default 8192 in one process, so the progress bar "
                             "moves even for slow metrics; 65536 per task with --workers)")
    parser.add_argument("-o", "--output", help="write the samples as CSV here")
    parser.add_argument("--bias", choices=("auto", "nominal", "per_sample"), default="auto",
                        help="small-signal values of diodes and TL074 op-amps in AC metrics: auto (default, "
                             "exact: the nominal operating point's for the samples proved to keep them, every "
                             "other sample's own), nominal (the nominal operating point's for all: wrong where "
                             "a sample clips) or per_sample (every sample's own, solved for all at once)")
    parser.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                        help="progress bar on stderr (default: when stderr is a terminal)")


def check_job_size(samples: int, *, workers: int = 1, keep_values: bool = False) -> None:
    """Refuse ``samples`` or ``workers`` over their budgets before anything is read or built.

    One toleranced element is assumed (the least a run can have); the run itself
    checks again with the real count (:func:`circuitlab.tolerance.montecarlo.plan_memory`).
    """
    from circuitlab.budgets import require, require_memory
    from circuitlab.tolerance.montecarlo import DEFAULT_CHUNK, plan_memory

    require("workers", workers, "--workers")
    shown = f"{samples:,}" if samples < 10**15 else f"{float(samples):.3g}"
    require_memory(plan_memory(samples, DEFAULT_CHUNK, 1, keep=keep_values),
                   f"a Monte Carlo run of {shown} samples")


def load_problem(args: argparse.Namespace):
    """The :class:`~circuitlab.tolerance.problem.ToleranceProblem` of ``mc``/``wc`` options."""
    from circuitlab.tolerance.problem import load_problem as load

    temperature = getattr(args, "temperature", None)
    return load(args.netlist, node=args.node, at=args.at, tolerances=args.tol, distribution=args.dist,
                sigmas=args.sigmas, temperature=tuple(temperature) if temperature else None)


def run(args: argparse.Namespace) -> int:
    import json
    import sys
    from dataclasses import replace

    from circuitlab.errors import CircuitlabError
    from circuitlab.tolerance.channels import has_channels, single_channel
    from circuitlab.tolerance.montecarlo import monte_carlo
    from circuitlab.tolerance.problem import tolerance_entries

    if args.n < 1:
        raise CircuitlabError(f"--n must be positive (got {args.n})")
    if args.workers < 1:
        raise CircuitlabError(f"--workers must be positive (got {args.workers})")
    if args.workers > 1 and args.dask_scheduler is not None:
        raise CircuitlabError("give --workers or --dask-scheduler, not both")
    check_job_size(args.n, workers=args.workers, keep_values=bool(args.output))
    from circuitlab.io.files import check_output

    problem = load_problem(args)
    circuit, node, tolerances, inputs, design = (problem.circuit, problem.node, problem.tolerances,
                                                 problem.inputs, problem.design)
    settings = dict(problem.settings)
    check_output(args.output, inputs, folders=[design.folder] if design is not None else [])
    if design is not None and args.node is None and has_channels(design):
        if args.output:
            raise CircuitlabError(f"-o writes one run's samples, but {design.name} is run channel by channel: "
                                  "give --node (one channel's output) with -o, or use --json")
        from circuitlab.cli.commands.mc_channels import run_channels

        return run_channels(args, design.with_values(settings) if settings else design,
                            tolerance_entries(args.tol, distribution=args.dist, sigmas=args.sigmas), settings)
    if design is not None and has_channels(design):
        channel = single_channel(design.with_values(settings) if settings else design, node,
                                 tolerance_entries(args.tol, distribution=args.dist, sigmas=args.sigmas))
        if channel is not None:  # --node inside one channel of a hierarchical design: that channel alone
            design, tolerances = channel
            circuit = design.circuit
    choice = resolve_limits(args, design, build_metric(args, node), settings)
    metric, ideal_opamps, limits, notes = choice.metric, choice.ideal_opamps, choice.limits, list(choice.notes)
    bar = None
    if args.progress is not False:
        try:
            from circuitlab.cli.progress import Progress
        except ImportError:  # pragma: no cover - the progress helper is part of the CLI
            Progress = None
        if Progress is not None:
            bar = Progress(args.n, "mc", force=bool(args.progress))
    chunk_size = args.chunk_size
    if chunk_size is None:  # samples depend only on the seed and their index, not on this
        chunk_size = 65536 if args.workers > 1 or args.dask_scheduler is not None else 8192
    executor = None
    try:
        if args.workers > 1:
            from concurrent.futures import ProcessPoolExecutor

            executor = ProcessPoolExecutor(args.workers)
        with scheduler_client(args) as client:
            result = monte_carlo(
                circuit, tolerances, metric, n=args.n, seed=args.seed, chunk_size=chunk_size,
                executor=executor, client=client, method=args.method, limits=limits,
                ideal_opamps=ideal_opamps, keep_values=True if args.output else None,
                progress=(lambda done, total: bar.set(done)) if bar is not None else None, bias=args.bias)
    finally:
        if bar is not None:
            bar.close()
        if executor is not None:
            executor.shutdown()
    choice = choice.checked(result.nominal_value)
    spec, limits, notes = choice.spec, choice.limits, list(choice.notes)
    if result.limits != limits:
        result = replace(result, limits=limits)
    if args.output:
        result.to_csv(args.output, inputs=inputs)
    if not args.json:
        summary = result.summary()
        unit = f" {result.unit}" if result.unit else ""
        print(f"{result.label}: n = {result.n}, seed = {result.seed}, evaluator = {result.method}")
        print(f"  nominal {summary['nominal']:.6g}{unit}, mean {result.mean:.6g}{unit}, "
              f"std {result.std:.4g}{unit}")
        print(f"  min {result.min:.6g}, max {result.max:.6g}, percentiles "
              + ", ".join(f"{q}%: {v:.6g}" for q, v in summary["percentiles"].items()))
        if result.nonlinear:
            print(f"  nonlinear {', '.join(result.nonlinear)}: {result.nonlinear_treatment}")
        elif result.bias_samples is not None:  # TL074 op-amps only
            print(f"  bias auto: {result.bias_samples['nominal']:,} samples at the nominal linearization "
                  f"(proved exact), {result.bias_samples['per_sample']:,} at their own operating point")
        if result.redrawn:
            print(f"  {result.redrawn} draws redrawn because a R, C or L value came out <= 0 "
                  f"({100 * result.redrawn / (result.n + result.redrawn):.3g} % of the draws): the values "
                  "follow the stated laws conditioned on positive values, not the laws themselves "
                  "(--dist lognormal stays positive without redrawing)")
        if summary["n_finite"] < result.n:
            print(f"  {result.n - summary['n_finite']} samples without a value (no crossing found)")
        for note in notes:
            print(f"  {note}")
        if spec is not None:
            print("  " + "\n  ".join(spec_lines(spec, float(result.nominal_value))))
        if limits is not None:
            print("  " + result.yield_analysis(lower=limits[0], upper=limits[1]).table()
                  .replace("\n", "\n  "))
        print(f"  {result.elapsed:.3g} s", file=sys.stderr)
    else:
        data = result.to_dict()
        if spec is not None:
            data["spec"] = spec.to_dict()
        if notes:
            data["spec_notes"] = notes
        print(json.dumps(data))
    return 0


def spec_lines(spec: Any, nominal: float) -> list[str]:
    """Text lines naming the spec line used and the definition it is measured with."""
    unit = f" {spec.unit}" if spec.unit else ""
    lines = [spec.describe(), f"  measured as the spec defines it: {spec.definition}"]
    if spec.changes:
        lines.append("  instead of the default: " + "; ".join(spec.changes))
    if spec.spec_nominal is not None:
        lines.append(f"  nominal {nominal:.7g}{unit} = the spec's own measurement of the nominal design "
                     f"({spec.spec_nominal:.7g}{unit})")
    return lines
