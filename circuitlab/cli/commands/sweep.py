"""``circuitlab sweep DESIGN --param NAME=start:stop:points[:log] ...``: families of responses.

For an AC design (the slip stage, the accelerometer RC) every combination of
the swept element / ``.param`` values gives one AC response of the output
node (like thesis Fig. 4.16 over R4); for a DC design (the FSR force
channel, ``[io] analysis = "dc"``) it gives DC transfer curves ``Vout(F)``
over the design's swept ``.param`` (like Fig. 2.10 over Rw).  DESIGN may
also be a plain netlist (then ``--node`` is required and the analysis is AC).

CSV (long format): the swept names, then ``freq_hz,mag_db,phase_deg`` (AC)
or the DC variable and ``vout`` (DC).
"""

from __future__ import annotations

import argparse

from circuitlab.cli.numbers import count, quantity
from circuitlab.cli.scheduler import add_scheduler_argument, scheduler_client


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("design", help="design folder (or its design.toml), or a SPICE netlist")
    parser.add_argument("--param", action="append", default=[], metavar="NAME=SPEC",
                        help="swept element or .param: NAME=start:stop:points[:log] or NAME=v1,v2,... (repeatable)")
    parser.add_argument("--node", help="output node (default: the design's [io] output)")
    parser.add_argument("--analysis", choices=("ac", "dc"), help="override the design's analysis")
    parser.add_argument("--fstart", type=quantity, default=1.0, help="AC start frequency, Hz (default 1)")
    parser.add_argument("--fstop", type=quantity, default=1e6, help="AC stop frequency, Hz (default 1e6)")
    parser.add_argument("--ppd", type=int, default=50, help="AC points per decade (default 50)")
    parser.add_argument("--points", type=count, default=50,
                        help="points of the DC variable when it is not given with --param (default 50)")
    parser.add_argument("--ideal-opamps", action="store_true", help="replace op-amps by ideal ones (AC)")
    parser.add_argument("-o", "--output", help="write the CSV here (default: print it)")
    parser.add_argument("--plot", help="write a PNG/SVG plot of the family here")
    parser.add_argument("--minus-3db", action="store_true",
                        help="AC: print each member's -3 dB points to stderr (3.0103 dB below its DC gain "
                             "when it passes DC, else its pass-band peak; refined on the exact response)")
    add_scheduler_argument(parser)


def run(args: argparse.Namespace) -> int:
    from circuitlab.analysis.sweep import SweepAxis, ac_family, dc_family
    from circuitlab.design.sweeps import sweep_problem
    from circuitlab.errors import CircuitlabError
    from circuitlab.io.files import check_output

    if args.plot:
        _plot_format(args.plot)  # refuse a bad suffix before computing
    if args.points < 1:
        raise CircuitlabError(f"--points must be >= 1 (got {args.points})")
    axes = [SweepAxis.parse(text) for text in args.param]
    problem = sweep_problem(args.design, node=args.node, analysis=args.analysis)
    inputs = problem.inputs
    for output in (args.output, args.plot):
        check_output(output, inputs, folders=list(problem.folders))
    if problem.analysis == "ac":
        if not axes:
            raise CircuitlabError("give at least one --param NAME=start:stop:points[:log]")
        with scheduler_client(args) as client:
            family = ac_family(problem.circuit, axes, node=problem.node, source=problem.source, fstart=args.fstart,
                               fstop=args.fstop, points_per_decade=args.ppd, ideal_opamps=args.ideal_opamps,
                               client=client)
        xlabel = None
    else:
        variable, axes = problem.split_axes(axes, points=args.points)
        with scheduler_client(args) as client:
            family = dc_family(problem.circuit, variable, axes, node=problem.node, client=client)
        xlabel = "force F (N)" if problem.sweeps_force() else None
    if args.minus_3db and problem.analysis == "ac":
        import sys

        from circuitlab.values import format_engineering

        for combination, points in zip(family.combinations(), family.minus_3db_points()):
            member = ", ".join(f"{name}={value:g}" for name, value in combination.items())
            found = ", ".join(format_engineering(float(p), "Hz", digits=6) for p in points) or "none"
            print(f"{member}: -3 dB points {found}", file=sys.stderr)
    text = family.to_csv(args.output, inputs=inputs) if args.output else family.to_csv()
    if not args.output:
        print(text, end="")
    if args.plot:
        _plot(family, args.plot, inputs, xlabel)
    return 0


def _plot_format(path: str) -> str:
    """Figure format (``"png"`` or ``"svg"``) from the suffix of ``path`` (none: png); others raise."""
    from pathlib import Path

    from circuitlab.errors import CircuitlabError

    suffix = Path(path).suffix.lower().lstrip(".") or "png"
    if suffix not in ("png", "svg"):
        raise CircuitlabError(f"--plot file must end in .png or .svg, got {Path(path).name!r}", source=path)
    return suffix


def _plot(family, path: str, inputs, xlabel) -> None:
    from circuitlab.figures import save_figure

    _plot_format(path)
    figure = family.plot() if hasattr(family, "frequency") else family.plot(xlabel=xlabel)
    save_figure(figure, path, dpi=120, inputs=inputs)
