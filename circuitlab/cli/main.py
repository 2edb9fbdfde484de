"""Entry point of the ``circuitlab`` command."""

from __future__ import annotations

import argparse
import importlib
import re
import sys
import warnings
from collections.abc import Sequence

# name -> (module under circuitlab.cli.commands, one-line help).
# Kept as data so ``circuitlab --help`` lists commands without importing them.
COMMANDS: dict[str, tuple[str, str]] = {
    "netlist": ("netlist", "print the normalized netlist"),
    "ac": ("ac", "AC small-signal sweep of a node"),
    "tf": ("tf", "transfer function from the AC source to a node (numeric or symbolic)"),
    "op": ("op", "DC operating point"),
    "dc": ("dc", "DC sweep of a source or .param"),
    "tran": ("tran", "transient simulation"),
    "meas": ("meas", "evaluate the netlist's .meas cards (AC, DC sweep, transient; per .step)"),
    "mc": ("mc", "tolerance Monte Carlo of a response metric"),
    "wc": ("wc", "worst-case (sensitivity, extreme-value and corner) analysis"),
    "check": ("check", "design-rule checks of a design"),
    "sweep": ("sweep", "family of responses over element values or .params"),
    "explore": ("explore", "rank E-series resistor choices"),
    "report": ("report", "HTML report of a design"),
    "validate": ("validate", "validate a PCB bill of materials against a design"),
    "slip": ("slip", "digital slip detection on a recording"),
    "c2d": ("c2d", "discrete-time equivalent of an analog transfer function"),
    "slip-compare": ("slip_compare", "analog vs discrete vs digital slip detection"),
    "grasp-sim": ("grasp_sim", "closed-loop slip prevention of a grasp (thesis 4.4.4), simulated"),
    "pitch": ("pitch", "grating pitch from three tactile units: estimate, Monte Carlo, spacing design"),
    "noise": ("noise", "noise analysis of a node: densities, contributors, integrated noise"),
}


def _available_commands() -> dict[str, tuple[str, str]]:
    from importlib.util import find_spec

    return {
        name: spec
        for name, spec in COMMANDS.items()
        if find_spec(f"circuitlab.cli.commands.{spec[0]}") is not None
    }


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line, like every other error of the CLI.

    ``circuitlab ac: error: argument --fstop: ... (see circuitlab ac --help)`` instead of
    argparse's usage block followed by the error; ``--help`` is unchanged.
    """

    def error(self, message: str):  # noqa: D401 - argparse's hook
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser(command: str | None = None, *, alone: bool = False) -> argparse.ArgumentParser:
    """Build the argument parser; fully populate only ``command``'s sub-parser.

    Parameters
    ----------
    command
        Name of the sub-command being run (a key of :data:`COMMANDS`); only its
        module is imported and its options declared, so ``--help`` stays fast.
        ``None`` declares the sub-commands without options.
    alone
        Declare no other sub-command than ``command``: all a run of it needs.  Each
        sub-parser costs about 0.4 ms (argparse looks its messages up in the locale
        catalogues), 8-17 ms for all of them; the top-level ``--help`` lists them all.
    """
    from circuitlab import __version__

    parser = OneLineParser(
        prog="circuitlab",
        description="Design and validate analog front ends of tactile and slip sensors.",
    )
    parser.add_argument("--version", action="version", version=f"circuitlab {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    commands = {command: COMMANDS[command]} if alone and command in COMMANDS else _available_commands()
    for name, (module_name, help_text) in commands.items():
        sub = subparsers.add_parser(name, help=help_text, description=help_text)
        if name == command:
            module = importlib.import_module(f"circuitlab.cli.commands.{module_name}")
            module.add_arguments(sub)
            sub.set_defaults(_run=module.run)
    return parser


_NEGATIVE_NUMBER = re.compile(r"^-\.?\d")


def attach_negative_values(parser: argparse.ArgumentParser, command: str,
                           arguments: Sequence[str]) -> list[str]:
    """``--stop -1m`` as ``--stop=-1m``: a negative number after an option is its value.

    argparse takes ``-1m`` (not a plain negative number to it: the SPICE suffix)
    for an option and stops with a multi-line usage and "expected one
    argument"; attached to its option the value reaches the command, which
    checks it in one line (``the stop time must be positive``).

    Parameters
    ----------
    parser
        The parser of :func:`build_parser` with ``command``'s options declared.
    command
        The sub-command.
    arguments
        The command line after the program name.

    Returns
    -------
    list of str
        ``arguments`` with every ``OPTION VALUE`` pair of a one-value option whose
        value starts like a negative number (``-1``, ``-1m``, ``-.5``, ``-2e-3``)
        written ``OPTION=VALUE`` (``-oVALUE`` for a short option); the rest
        unchanged (options of several values, flags), and nothing after ``--``.
    """
    subparsers = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
    sub = subparsers.choices.get(command) if subparsers is not None else None
    if sub is None:
        return list(arguments)
    # options of one value only: a value of a multi-value option (nargs=2, "+") is left to
    # argparse, which reads "-20 60" there (plain negative numbers are values to it)
    takes_value = {option for action in sub._actions
                   if action.option_strings and action.nargs in (None, "?")
                   for option in action.option_strings}
    result: list[str] = []
    k = 0
    while k < len(arguments):
        word = arguments[k]
        if word == "--":
            result += arguments[k:]
            break
        if word in takes_value and k + 1 < len(arguments) and _NEGATIVE_NUMBER.match(arguments[k + 1]):
            value = arguments[k + 1]
            result.append(f"{word}={value}" if word.startswith("--") else f"{word}{value}")
            k += 2
            continue
        result.append(word)
        k += 1
    return result


def _one_line_warning(command: str):
    """A ``warnings.formatwarning`` giving ``circuitlab CMD: warning: message``.

    Python's default text adds the library file, line and source text, which tell
    a user nothing; a warning that is not circuitlab's own keeps its category.
    Only the text changes: warnings recorded by ``catch_warnings(record=True)``
    (``pytest.warns``) are recorded as before.
    """
    from circuitlab.errors import NumericalWarning

    def format_warning(message, category, filename, lineno, line=None) -> str:  # noqa: ANN001, ARG001
        kind = "" if issubclass(category, NumericalWarning) else f"{category.__name__}: "
        return f"circuitlab {command}: warning: {kind}{' '.join(str(message).split())}\n"

    return format_warning


def _run_with_one_line_warnings(args: argparse.Namespace) -> int:
    previous = warnings.formatwarning
    warnings.formatwarning = _one_line_warning(args.command)
    try:
        return int(args._run(args) or 0)
    finally:
        warnings.formatwarning = previous


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status.

    Parameters
    ----------
    argv
        Arguments after the program name (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success, the sub-command's status (e.g. 1 for a failed check), 2
        for a user error (printed as one line on stderr), 130 when interrupted.
        argparse usage errors exit through :class:`SystemExit` with status 2.
    """
    from circuitlab.errors import CircuitlabError

    arguments = list(sys.argv[1:] if argv is None else argv)
    command = next((a for a in arguments if not a.startswith("-")), None)
    known = command in COMMANDS
    # the command first (``circuitlab ac ...``): its sub-parser is all the parse needs
    parser = build_parser(command if known else None, alone=known and arguments[0] == command)
    if command in COMMANDS:
        arguments = attach_negative_values(parser, command, arguments)
    args = parser.parse_args(arguments)
    if getattr(args, "_run", None) is None:
        parser.print_help()
        return 2
    try:
        return _run_with_one_line_warnings(args)
    except CircuitlabError as error:
        print(f"circuitlab {args.command}: error: {error}", file=sys.stderr)
        return 2
    except FileNotFoundError as error:
        print(f"circuitlab {args.command}: error: {error.filename}: no such file", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"circuitlab {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except OSError as error:  # a folder given as a file, no permission, disk full, ...
        where = f"{error.filename}: " if error.filename is not None else ""
        reason = error.strerror or str(error)
        print(f"circuitlab {args.command}: error: {where}{reason}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
