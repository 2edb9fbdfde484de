"""``circuitlab tran NETLIST --stop T --step DT --node N [--node M ...] [-o out.csv]``.

Transient simulation.  ``--step`` is the output step and, unless
``--max-step`` is given, the largest internal step (as ngspice's
``tran tstep tstop``).  The CSV has a ``time_s`` column, then one ``v(N)``
column per ``--node``, on the uniform grid ``0, step, 2 step, ... stop``
(``--all-points`` writes the accepted time points instead).
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("netlist", help="SPICE netlist file")
    parser.add_argument("--stop", help="stop time, e.g. 6.5 or 10m (default: the .tran card)")
    parser.add_argument("--step", help="output step, e.g. 10u (default: the .tran card)")
    parser.add_argument("--node", action="append", dest="nodes", metavar="N",
                        help="node (or v(N), i(V1)) to write; repeat for more (default: all nodes)")
    parser.add_argument("--start", default="0", help="drop results before this time (default 0)")
    parser.add_argument("--max-step", help="largest internal step (default: the output step)")
    parser.add_argument("--method", choices=("trap", "trapezoidal", "bdf2", "gear"),
                        default="trapezoidal", help="integration method (default trapezoidal)")
    parser.add_argument("--uic", action="store_true",
                        help="skip the operating point; start from .ic values (SPICE uic)")
    parser.add_argument("--all-points", action="store_true",
                        help="write the accepted time points instead of the uniform output grid")
    parser.add_argument("--engine", choices=("builtin", "ngspice"), default="builtin",
                        help="simulation engine (default builtin)")
    parser.add_argument("--stats", action="store_true",
                        help="print step statistics to stderr (builtin engine only)")
    parser.add_argument("-o", "--output", help="write CSV here (default: standard output)")


def _time(text: str | None, what: str) -> float | None:
    # the command line's number rule (cli/numbers.py), so a bare capital M is refused here too
    from circuitlab.cli.numbers import quantity
    from circuitlab.errors import AnalysisError

    if text is None:
        return None
    try:
        return quantity(text)
    except argparse.ArgumentTypeError as error:
        if "ambiguous" in str(error):
            raise AnalysisError(f"{what}: {error}") from None
        raise AnalysisError(f"cannot read {what} {text!r} (use a number such as 6.5, 10m or 10u)") from None


#: bytes per number of the written grid: the resampled column, the stacked table and its CSV text
_GRID_BYTES_PER_NUMBER = 8 + 8 + 24


def _check_output_size(circuit, args: argparse.Namespace, *, stop: float, step: float, start: float,
                       max_step: float | None) -> None:
    """Refuse a run whose kept points, resampled grid and CSV text exceed the memory budget.

    Checked before the operating point, for both engines: the simulated points
    (:func:`circuitlab.analysis.tran.output_bytes`) plus the uniform output grid
    ``(stop - start) / step + 1`` rows and its text, one column per node.
    """
    import math

    from circuitlab.analysis.tran import output_bytes
    from circuitlab.budgets import require_memory

    if not (math.isfinite(stop) and math.isfinite(step) and math.isfinite(start)) or start >= stop:
        return  # the analysis names what is wrong
    signals = len(args.nodes) if args.nodes else len(circuit.flatten(check=False).nodes)
    internal = max_step if max_step is not None and max_step > 0 else min(step, (stop - start) / 50)
    rows = (stop - start) / step + 1
    need = output_bytes(stop, internal, signals) + rows * (signals + 1) * _GRID_BYTES_PER_NUMBER
    require_memory(need, f"the transient to {stop:g} s at a {step:g} s step ({rows:.3g} output rows x "
                         f"{signals + 1} columns of CSV; use a larger --step, a shorter --stop or fewer "
                         "--node)")


def run(args: argparse.Namespace) -> int:
    import sys

    from circuitlab.analysis.tran import tran_times
    from circuitlab.errors import AnalysisError
    from circuitlab.netlist.circuit import Circuit

    from circuitlab.io.files import check_output

    circuit = Circuit.from_spice(args.netlist)
    inputs = circuit.input_files or (args.netlist,)
    check_output(args.output, inputs)
    # a value taken from the .tran card is checked and located there (file:line: .tran: ...)
    stop, step = tran_times(circuit, stop=_time(args.stop, "--stop"), step=_time(args.step, "--step"))
    if stop is None or step is None:
        raise AnalysisError("give --stop and --step (the netlist has no .tran card)")
    start = _time(args.start, "--start") or 0.0
    max_step = _time(args.max_step, "--max-step")
    _check_output_size(circuit, args, stop=stop, step=step, start=start, max_step=max_step)
    from circuitlab.analysis.tran import transient
    from circuitlab.cli.progress import Progress

    with Progress(1.0, "tran") as bar:
        result = transient(circuit, stop=stop, step=step, start=start, max_step=max_step, nodes=args.nodes,
                           method=args.method, uic=args.uic or None, progress=bar.set, engine=args.engine)
    if args.stats:
        print(result.step_statistics(), file=sys.stderr)
    if not args.all_points:
        # the grid starts at --start for both engines: ngspice writes no t = 0 point with uic
        # (its first is at step/100), where the first sample is held
        result = result.resample(step, start=start, stop=stop)
    if args.output:
        result.to_csv(args.output, inputs=inputs)
    else:
        sys.stdout.write(result.to_csv())
    return 0
