"""How ``mc`` and ``wc`` turn their options into a metric and its limits (shared by the per-channel runner)."""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["build_metric", "resolve_limits"]


def build_metric(args: argparse.Namespace, node: str):
    """The metric object of the options."""
    from circuitlab.tolerance.metrics import metric_from_name
    from circuitlab.values import parse_value

    frequency = parse_value(args.freq) if args.freq is not None else None
    options = {}
    if args.metric in ("peak_db", "f_peak", "f3db"):
        options = {"fstart": 1.0 if args.fstart is None else args.fstart,
                   "fstop": 1e6 if args.fstop is None else args.fstop, "points_per_decade": args.ppd}
        if args.metric == "f3db":
            options.update(edge=args.edge or "first", reference_db=args.reference_db, drop_db=args.drop_db)
    return metric_from_name(args.metric, node=node, frequency=frequency, reference=args.reference,
                            source=args.source, **options)


def resolve_limits(args: argparse.Namespace, design: Any, metric: Any, settings: dict) -> Any:
    """The :class:`~circuitlab.tolerance.spec_limits.MetricLimits` of the options (``--lower/--upper``, ``--spec``)."""
    from circuitlab.tolerance.spec_limits import resolve_limits as resolve

    return resolve(design, metric, lower=args.lower, upper=args.upper, use_spec=args.spec,
                   ideal_opamps=args.ideal_opamps, at=settings, edge_given=getattr(args, "edge", None) is not None,
                   band_given=getattr(args, "fstart", None) is not None or getattr(args, "fstop", None) is not None)
