"""The sensors results speak the export vocabulary of ``analysis/results_ac.py``.

:class:`HysteresisResult` of a load/unload cycle whose branches differ by ``0.2 sin(pi F / 10)`` V
over a 3 V span (hysteresis 0.2 / 3 = 6.667 %), an :class:`FsrFit` of the thesis' eq. 2.7 with
noise, and a six-position :class:`AccelerometerCalibration`: ``to_csv`` read back equals
``to_dict`` to 1e-12, ``to_dict`` is strict JSON, ``to_dataframe`` raises one line naming pandas
(or gives the CSV's columns), ``plot`` returns a Figure (the calibration, a table of six numbers,
has none), and a CSV is never written onto an input.
"""

from __future__ import annotations

import csv
import io

import matplotlib

matplotlib.use("Agg")
import numpy as np
import pytest

from support import assert_export_contract

from circuitlab.errors import CircuitlabError
from circuitlab.sensors import accelerometer, fsr
from circuitlab.sensors.fsr.hysteresis import hysteresis

try:
    import pandas  # noqa: F401
    HAVE_PANDAS = True
except ImportError:
    HAVE_PANDAS = False

FORCE = np.linspace(0.0, 10.0, 21)
LOAD = 4 - 0.3 * FORCE + 0.1 * np.sin(np.pi * FORCE / 10)
UNLOAD = 4 - 0.3 * FORCE - 0.1 * np.sin(np.pi * FORCE / 10)


def test_csv_is_the_dict_and_the_branches(tmp_path):
    result = hysteresis(FORCE, LOAD, FORCE[::-1], UNLOAD[::-1])
    path = tmp_path / "hysteresis.csv"
    text = result.to_csv(path)
    assert path.read_text() == text
    rows = list(csv.DictReader(io.StringIO(text)))
    data = result.to_dict()
    for name, key in (("force_n", "force_n"), ("vout_load_v", "vout_load_v"), ("difference_v", "difference_v")):
        assert np.allclose([float(row[name]) for row in rows], data[key], rtol=1e-12, atol=0)
    assert np.allclose([float(row["vout_unload_v"]) for row in rows], UNLOAD, rtol=1e-12, atol=1e-15)
    assert data["percent"] == pytest.approx(100 * 0.2 / 3.0, rel=1e-12)
    assert max(data["difference_v"]) == pytest.approx(data["max_difference"], rel=1e-12)


def fsr_fit():
    force = np.linspace(0.2, 8.0, 30)
    true = (-2.691, 4.917, -5426.0, -3.901)  # thesis Table 2.2.1, robotic tripod, thumb
    vout = true[2] / (2200.0 + 10.0 ** true[1] * force ** true[0]) - true[3]
    return fsr.fit_calibration(force, vout + np.random.default_rng(9).normal(0.0, 0.01, force.size),
                               constrain_a_negative=True)


def calibration():
    sensitivity, offset = np.array([0.175, 0.174, 0.181]), np.array([0.890, 0.887, 0.958])
    return accelerometer.six_position_calibration(accelerometer.ORIENTATION_GRAVITY * sensitivity + offset)


def test_fit_and_calibration_csv_are_the_dict(tmp_path):
    fit, data = fsr_fit(), fsr_fit().to_dict()
    rows = list(csv.DictReader(io.StringIO(fit.to_csv(tmp_path / "fit.csv"))))
    for name in ("force_N", "vout_V", "fitted_V", "residual_V"):
        assert np.allclose([float(row[name]) for row in rows], data[name], rtol=1e-12, atol=1e-15), name
    assert data["a"] < 0 and data["r_squared"] > 0.99
    cal, data = calibration(), calibration().to_dict()
    rows = list(csv.DictReader(io.StringIO(cal.to_csv(tmp_path / "cal.csv"))))
    assert [row["axis"] for row in rows] == data["axis"] == ["x", "y", "z"]
    assert np.allclose([float(row["offset_V"]) for row in rows], data["offset_V"], rtol=1e-12)
    assert np.allclose(data["sensitivity_V_per_g"], [0.175, 0.174, 0.181], rtol=1e-12)  # the readings' own S


@pytest.mark.parametrize("name", ["hysteresis", "fit", "calibration"])
def test_dict_json_dataframe_plot_and_inputs(tmp_path, name):
    result = {"hysteresis": lambda: hysteresis(FORCE, LOAD, FORCE, UNLOAD), "fit": fsr_fit,
              "calibration": calibration}[name]()
    assert_export_contract(result, tmp_path, plot=name != "calibration")


def test_pitch_csv_text_is_written_atomically_and_never_onto_an_input(tmp_path):
    from circuitlab.sensors.pitch.design import rank_spacings
    from circuitlab.sensors.pitch.montecarlo import pitch_monte_carlo

    ranking = rank_spacings((0.3e-3, 2.5e-3), 200.0, dx_range=(1.0e-3, 1.4e-3), step=0.2e-3, pitches=6)
    run = pitch_monte_carlo(1.0e-3, 1.2e-3, dp_values=[0.5e-3, 1.0e-3], iterations=20, seed=2)
    for result, rows in ((ranking, ranking.dx12.size), (run, 2)):
        path = tmp_path / "out.csv"
        text = result.to_csv(path)
        assert path.read_text() == text == result.to_csv() and len(text.splitlines()) == 1 + rows
        source = tmp_path / "in.csv"
        source.write_text("x\n")
        with pytest.raises(CircuitlabError):
            result.to_csv(source, inputs=[source])
        assert source.read_text() == "x\n"
