"""``circuitlab sweep`` calls the API: :func:`circuitlab.design.sweeps.sweep_problem` gives what it sweeps.

The FSR channel's DC family from the API (the design's force range, 5 points, over two Rw) is the
CSV the command prints, byte for byte (the values themselves are checked against the bridge's
closed form in tests/analysis/test_sweep.py); its x axis is the FSR force; a plain netlist needs
a node and sweeps AC.
"""

from __future__ import annotations

import numpy as np
import pytest

from support import DESIGNS
from circuitlab.analysis.sweep import SweepAxis, dc_family
from circuitlab.cli.main import main
from circuitlab.design.sweeps import sweep_problem
from circuitlab.errors import CircuitlabError


def test_the_api_family_is_the_commands_csv(capsys):
    problem = sweep_problem(DESIGNS / "fsr_force_channel")
    assert (problem.analysis, problem.dc_param, problem.sweeps_force()) == ("dc", "F", True)
    variable, axes = problem.split_axes([SweepAxis.parse("RW=1k,2.2k")], points=5)
    assert variable.name == "F" and np.allclose(variable.values, np.linspace(*problem.dc_range, 5), rtol=0, atol=0)
    text = dc_family(problem.circuit, variable, axes, node=problem.node).to_csv()
    assert main(["sweep", str(DESIGNS / "fsr_force_channel"), "--param", "RW=1k,2.2k", "--points", "5"]) == 0
    assert capsys.readouterr().out == text


def test_a_netlist_needs_its_node_and_sweeps_ac():
    netlist = DESIGNS / "accelerometer_rc" / "accelerometer_rc.cir"
    with pytest.raises(CircuitlabError, match="--node is required"):
        sweep_problem(netlist)
    problem = sweep_problem(netlist, node="out")
    assert (problem.analysis, problem.design, problem.sweeps_force()) == ("ac", None, False)
    with pytest.raises(CircuitlabError, match="needs the swept .param"):
        problem.split_axes([], points=5)
