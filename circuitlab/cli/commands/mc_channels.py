"""``circuitlab mc`` on a hierarchical design: one Monte Carlo per channel, and the board's yield.

A design whose top level repeats one subcircuit per channel
(:func:`circuitlab.design.channels.channels`) is run channel by channel
(:mod:`circuitlab.tolerance.channels`): each channel alone, its ``[io]``
roles and spec nodes rebound, judged against the same ``[spec]`` target;
the output is a table per channel and the yield of the whole board.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

__all__ = ["run_channels"]


def _first_output(design: Any) -> str:
    """The output node the first channel's label names (the design's ``[io] output``)."""
    return design.io.output


def run_channels(args: argparse.Namespace, design: Any, extra: Any, settings: dict) -> int:
    """Run the Monte Carlo of ``design`` channel by channel; print the per-channel and board yields.

    Parameters
    ----------
    args
        The parsed ``mc`` options.
    design
        The loaded hierarchical design (``--at`` settings applied).
    extra
        The ``--tol`` entries (a :class:`~circuitlab.tolerance.sampling.ToleranceSet`); entries naming
        no part of a channel are left out of that channel.
    settings
        The ``--at`` settings (for the spec lookup).
    """
    from circuitlab.errors import CircuitlabError

    if args.dask_scheduler is not None:
        raise CircuitlabError("--dask-scheduler is not available for a design run channel by channel; use --workers")
    executor = None
    if args.workers > 1:
        from concurrent.futures import ProcessPoolExecutor

        executor = ProcessPoolExecutor(args.workers)
    try:
        return _run(args, design, extra, settings, executor)
    finally:
        if executor is not None:
            executor.shutdown()


def _run(args: argparse.Namespace, design: Any, extra: Any, settings: dict, executor: Any) -> int:
    from circuitlab.cli.commands.mc_metrics import build_metric, resolve_limits
    from circuitlab.design.channels import channel_design, channels
    from circuitlab.tolerance.channels import board_yield, channel_seed, channel_tolerances
    from circuitlab.tolerance.montecarlo import monte_carlo

    names, results, limits_list, notes_all = [], [], [], []
    for index, channel in enumerate(c for c in channels(design) if c.output is not None):
        single = channel_design(design, channel)
        tolerances = channel_tolerances(single, extra, channel.instance)
        choice = resolve_limits(args, single, build_metric(args, single.io.output), settings)
        result = monte_carlo(single.circuit, tolerances, choice.metric, n=args.n, seed=channel_seed(args.seed, index),
                             chunk_size=args.chunk_size or 8192, method=args.method, limits=choice.limits,
                             ideal_opamps=choice.ideal_opamps, executor=executor)
        choice = choice.checked(result.nominal_value)
        names.append(channel.instance)
        results.append(result)
        limits_list.append(tuple(choice.limits) if choice.limits is not None else (None, None))
        notes_all += [f"{channel.instance}: {note}" for note in choice.notes]
    board = board_yield(names, results, limits_list)
    if args.json:
        print(json.dumps({**board.to_dict(), "seed": args.seed, "metric": results[0].metric, "notes": notes_all}))
        return 0
    first = results[0]
    unit = f" {first.unit}" if first.unit else ""
    low, high = limits_list[0]
    judged = (f"against [{low if low is not None else '-inf'}, {high if high is not None else 'inf'}]{unit}"
              if (low, high) != (None, None) else "without limits")
    label = first.label.replace(f"V({_first_output(design)})", "V(each channel's output)")
    print(f"{label} of {design.name}, {len(names)} channels one by one: n = {board.n} per channel, "
          f"seed = {args.seed} (channel k draws from SeedSequence([seed, k])), evaluator = {first.method}, "
          f"{judged}")
    print("  " + board.table().replace("\n", "\n  "))
    for note in dict.fromkeys(notes_all):
        print(f"  {note}")
    print(f"  {sum(r.elapsed for r in results):.3g} s", file=sys.stderr)
    return 0
