"""`circuitlab --help` and every `circuitlab COMMAND --help` stay light.

The CLI imports its commands lazily, so asking for help must not load sympy, matplotlib,
scipy, numba or even numpy (together ~1-2 s of start-up on the project machine).  The
check reads the interpreter's own import log (``-X importtime``), so it cannot pass by
accident: the control case (``circuitlab tf``, which needs sympy) must show sympy.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from circuitlab.cli.main import COMMANDS

HEAVY = ("numpy", "scipy", "sympy", "matplotlib", "numba", "control")


def _imported(*arguments: str) -> set[str]:
    completed = subprocess.run([sys.executable, "-X", "importtime", "-m", "circuitlab", *arguments],
                               capture_output=True, text=True, timeout=120)
    assert completed.returncode == 0, completed.stderr[-2000:]
    names = set()
    for line in completed.stderr.splitlines():
        if line.startswith("import time:") and "|" in line:
            names.add(line.rsplit("|", 1)[1].strip().split(".")[0])
    return names


def test_top_level_help_imports_nothing_heavy() -> None:
    assert not set(HEAVY) & _imported("--help")


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_command_help_imports_nothing_heavy(command: str) -> None:
    assert not set(HEAVY) & _imported(command, "--help")


def test_the_import_log_does_see_heavy_modules(tmp_path) -> None:
    netlist = tmp_path / "rc.cir"
    netlist.write_text("rc\nV1 in 0 ac 1\nR1 in out 1k\nC1 out 0 1u\n.end\n")
    assert {"numpy", "sympy"} <= _imported("tf", str(netlist), "--node", "out", "--symbolic")


def test_a_run_declares_only_its_own_command() -> None:
    """``circuitlab ac ...`` parses with the ``ac`` sub-parser alone; ``--help`` lists every command."""
    import argparse

    from circuitlab.cli.main import build_parser

    def commands(parser: argparse.ArgumentParser) -> list[str]:
        action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        return list(action.choices)

    assert commands(build_parser("ac", alone=True)) == ["ac"]
    assert commands(build_parser("ac")) == list(COMMANDS)
    assert commands(build_parser(None, alone=True)) == list(COMMANDS)
    parsed = build_parser("ac", alone=True).parse_args(["ac", "x.cir", "--node", "out", "--ppd", "7"])
    assert (parsed.command, parsed.netlist, parsed.node, parsed.ppd) == ("ac", "x.cir", "out", 7)
    # an option before the command: the top-level parser's own help and errors need them all
    listed = subprocess.run([sys.executable, "-m", "circuitlab", "--help", "ac"], capture_output=True,
                            text=True, check=False)
    assert listed.returncode == 0 and all(name in listed.stdout for name in COMMANDS)
