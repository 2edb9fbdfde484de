"""Every tolerance result speaks the export vocabulary of ``analysis/results_ac.py``.

For the Monte Carlo, yield, sensitivity, extreme-value, corner, worst-case and board results:
``to_csv`` written to a file and read back with the csv module equals the result's own numbers
(to_dict values, or its arrays) to 1e-12; ``to_dict`` passes ``json.dumps(allow_nan=False)``
(strict JSON); ``to_dataframe`` equals the CSV (or, without pandas, raises one line naming
pandas); ``plot`` returns a matplotlib Figure; a CSV never overwrites an input.  The spec
matching of ``circuitlab mc`` is the API's: :meth:`ToleranceProblem.limits_for` on a design
gives the same spec, limits and yield as the command's JSON.
"""

from __future__ import annotations

import csv
import io
import json
import math

import matplotlib

matplotlib.use("Agg")
import numpy as np
import pytest
from matplotlib.figure import Figure

from support import DESIGNS
from circuitlab.errors import AnalysisError, CircuitlabError
from circuitlab.netlist.circuit import Circuit
from circuitlab.tolerance.channels import board_yield
from circuitlab.tolerance.metrics import F3db, GainDb
from circuitlab.tolerance.montecarlo import monte_carlo
from circuitlab.tolerance.problem import load_problem
from circuitlab.tolerance.worstcase import worst_case

RC = "rc\nV1 in 0 ac 1\nR1 in out 1k\nR2 out 0 4k\nC1 out 0 100n\n"
TOLERANCES = {"R1": "1%", "R2": "2%", "C1": "5%"}
try:
    import pandas  # noqa: F401
    HAVE_PANDAS = True
except ImportError:
    HAVE_PANDAS = False


@pytest.fixture(scope="module")
def results():
    circuit = Circuit.from_spice(RC)
    metric = GainDb("out", frequency=1e3)
    samples = monte_carlo(circuit, TOLERANCES, metric, n=3000, seed=3, limits=(-3.5, -2.9))
    case = worst_case(circuit, TOLERANCES, metric, monte_carlo=samples)
    board = board_yield(["X1", "X2"], [samples, samples], [(-3.5, -2.9), (-3.4, None)])
    return {"monte_carlo": samples, "yield": samples.yield_analysis(lower=-3.5, upper=-2.9),
            "sensitivity": case.sensitivity, "extreme_value": case.eva, "corners": case.corners,
            "worst_case": case, "board": board}


def read_back(result, path):
    """Write ``result.to_csv(path)`` and read the file back as columns of text."""
    result.to_csv(path)
    rows = list(csv.DictReader(io.StringIO(path.read_text())))
    return {name: [row[name] for row in rows] for name in rows[0]}


def number(text):
    return math.nan if text == "" else float(text)


def close(actual, expected):
    actual = np.array([number(a) if isinstance(a, str) else a for a in actual], dtype=float)
    expected = np.array([math.nan if e is None else e for e in expected], dtype=float)
    return np.allclose(actual, expected, rtol=1e-12, atol=0, equal_nan=True)


@pytest.mark.parametrize("name", ["monte_carlo", "yield", "sensitivity", "extreme_value", "corners",
                                  "worst_case", "board"])
def test_to_dict_is_strict_json_and_plot_is_a_figure(results, name):
    result = results[name]
    data = result.to_dict()
    assert json.loads(json.dumps(data, allow_nan=False)) == data
    figure = result.plot()
    assert isinstance(figure, Figure) and figure.axes


def test_monte_carlo_and_yield_csv_read_back_exactly(results, tmp_path):
    samples, judged = results["monte_carlo"], results["yield"]
    table = read_back(samples, tmp_path / "mc.csv")
    assert close(table["gain_db"], samples.samples)
    assert close(table["R2"], samples.values["R2"])
    table = read_back(judged, tmp_path / "y.csv")
    data = judged.to_dict()
    assert close(table["gain_db"], samples.samples)
    # the pass column recounted equals the summary's counts
    assert sum(int(p) for p in table["passed"]) == data["passed"] == samples.n - data["below"] - data["above"]


def test_worst_case_tables_read_back_exactly(results, tmp_path):
    case = results["worst_case"]
    data = case.to_dict()
    table = read_back(case, tmp_path / "wc.csv")
    elements = table["element"]
    assert sorted(elements) == sorted(TOLERANCES)
    assert close(table["derivative"], [data["sensitivities"][e]["derivative"] for e in elements])
    assert close(table["normalized"], [data["sensitivities"][e]["normalized"] for e in elements])
    assert close(table["eva_down"], [data["eva"]["contributions"][e][0] for e in elements])
    assert close(table["eva_up"], [data["eva"]["contributions"][e][1] for e in elements])
    assert table["low_corner"] == [data["corners"]["low_corner"][e] for e in elements]
    eva = results["extreme_value"]
    table = read_back(eva, tmp_path / "eva.csv")
    assert close(table["up"], [eva.to_dict()["contributions"][e][1] for e in table["element"]])
    sensitivity = results["sensitivity"]
    table = read_back(sensitivity, tmp_path / "s.csv")
    assert close(table["derivative"], [sensitivity.to_dict()["elements"][e]["derivative"] for e in table["element"]])
    corners = results["corners"]
    table = read_back(corners, tmp_path / "c.csv")
    values = np.array([float(v) for v in table["value"]])
    assert len(values) == 2 ** 3 == corners.to_dict()["count"]
    assert values.min() == corners.to_dict()["low"] and values.max() == corners.to_dict()["high"]
    lowest = int(np.argmin(values))
    assert {e: table[e][lowest] for e in TOLERANCES} == corners.to_dict()["low_corner"]


def test_board_csv_reads_back_its_dict(results, tmp_path):
    board = results["board"]
    data = board.to_dict()
    table = read_back(board, tmp_path / "b.csv")
    assert table["channel"] == [c["channel"] for c in data["channels"]]
    for column in ("nominal", "mean", "std", "yield"):
        assert close(table[column], [c[column] for c in data["channels"]])
    assert close(table["upper"], [c["limits"][1] for c in data["channels"]])


def test_non_finite_numbers_are_null_in_to_dict():
    one = monte_carlo(Circuit.from_spice(RC), TOLERANCES, GainDb("out", frequency=1e3), n=1, seed=1)
    assert math.isnan(one.std) and one.to_dict()["std"] is None
    json.dumps(one.to_dict(), allow_nan=False)


@pytest.mark.parametrize("name", ["monte_carlo", "yield", "worst_case", "corners", "board"])
def test_to_dataframe_is_the_csv_table(results, name):
    result = results[name]
    if not HAVE_PANDAS:
        with pytest.raises(AnalysisError) as error:
            result.to_dataframe()
        assert "pandas" in str(error.value) and "\n" not in str(error.value)
        return
    frame = result.to_dataframe()
    header = result.to_csv().splitlines()[0].split(",")
    assert list(frame.columns) == header and len(frame) == len(result.to_csv().splitlines()) - 1


def test_a_csv_never_overwrites_an_input(results, tmp_path):
    netlist = tmp_path / "rc.cir"
    netlist.write_text(RC)
    for name in ("worst_case", "yield", "board"):
        with pytest.raises(CircuitlabError):
            results[name].to_csv(netlist, inputs=[netlist])
    assert netlist.read_text() == RC


def test_api_spec_matching_equals_the_mc_command(capsys):
    """``circuitlab mc DESIGN --metric f3db`` judges against the spec the API chooses, with the same yield."""
    from circuitlab.cli.main import main

    folder = DESIGNS / "accelerometer_rc"
    assert main(["mc", str(folder), "--metric", "f3db", "--n", "2000", "--seed", "2", "--json",
                 "--no-progress"]) == 0
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    problem = load_problem(folder)
    choice = problem.limits_for(F3db(problem.node), edge_given=False)
    assert choice.spec is not None and choice.spec.name == "fc_hz"
    result = monte_carlo(problem.circuit, problem.tolerances, choice.metric, n=2000, seed=2,
                         limits=choice.limits, ideal_opamps=choice.ideal_opamps, chunk_size=8192)
    choice = choice.checked(result.nominal_value)
    assert printed["spec"] == choice.spec.to_dict()
    assert printed["yield"] == result.to_dict()["yield"]
    assert printed["mean"] == result.to_dict()["mean"]
