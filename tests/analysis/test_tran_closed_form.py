"""Transient analysis against closed forms.

Oracles: RC charge/discharge (exact response to a finite-rise PULSE), series RLC
ringing (underdamped step response), RC with a SIN source (exact response including
the transient term), PWL ramps (inline, file, arrays) through RC, a resistive half-wave
rectifier (Lambert W solution of the diode equation), a peak detector's exponential
hold, .ic / uic discharges, and where breakpoints and steps fall.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from circuitlab.analysis.tran import transient
from circuitlab.models.diodes import THERMAL_VOLTAGE
from circuitlab.netlist.circuit import Circuit

METHODS = ("trapezoidal", "bdf2")


def _ramp_response(t: np.ndarray, tau: float, slope_time: float) -> np.ndarray:
    """RC response to a unit ramp of duration ``slope_time`` starting at t = 0 (then held)."""
    def f(x):
        x = np.maximum(x, 0.0)
        return (x - tau * (1 - np.exp(-x / tau))) / slope_time

    return f(t) - f(t - slope_time)


@pytest.mark.parametrize("method", METHODS)
def test_rc_charge_and_discharge(method: str) -> None:
    tau, rise, width = 1e-3, 1e-9, 5e-3
    rc = Circuit.from_spice(f"rc\nV1 in 0 PULSE(0 1 0 {rise} {rise} {width} 20m)\n"
                            "R1 in out 1k\nC1 out 0 1u\n")
    result = transient(rc, stop=10e-3, step=10e-6, method=method, nodes=["out"])
    t = result.time
    exact = _ramp_response(t, tau, rise) - _ramp_response(t - rise - width, tau, rise)
    error = np.max(np.abs(result["out"] - exact))
    assert error < 2e-4, error
    # charging at one time constant and discharging one time constant after the fall
    assert abs(result.at(1e-3)["v(out)"] - (1 - math.exp(-1))) < 2e-4
    v_fall = 1 - math.exp(-width / tau)
    assert abs(result.at(6e-3)["v(out)"] - v_fall * math.exp(-1)) < 2e-4


@pytest.mark.parametrize("method", METHODS)
def test_rlc_ringing(method: str) -> None:
    inductance, capacitance, resistance = 10e-3, 1e-6, 20.0
    rlc = Circuit.from_spice(f"rlc\nV1 in 0 PULSE(0 1 0 1n)\nR1 in a {resistance}\n"
                             f"L1 a out {inductance}\nC1 out 0 {capacitance}\n")
    result = transient(rlc, stop=5e-3, step=1e-6, method=method, nodes=["out", "i(L1)"])
    alpha = resistance / (2 * inductance)
    omega0 = 1 / math.sqrt(inductance * capacitance)
    omega_d = math.sqrt(omega0**2 - alpha**2)
    t = result.time
    exact = 1 - np.exp(-alpha * t) * (np.cos(omega_d * t) + alpha / omega_d * np.sin(omega_d * t))
    assert np.max(np.abs(result["out"] - exact)) < 2e-3
    current = capacitance * np.exp(-alpha * t) * (omega0**2 / omega_d) * np.sin(omega_d * t)
    assert np.max(np.abs(result["i(L1)"] - current)) < 2e-3 * np.max(np.abs(current))


def test_sine_through_rc_including_the_transient() -> None:
    frequency, tau = 1e3, 1e3 * 159.15494309189535e-9
    rc = Circuit.from_spice("rc\nV1 in 0 SIN(0 1 1k)\nR1 in out 1k\nC1 out 0 159.15494309189535n\n")
    result = transient(rc, stop=3e-3, step=2e-6, nodes=["out"])
    w = 2 * math.pi * frequency
    t = result.time
    wt = w * tau
    exact = (np.sin(w * t) - wt * np.cos(w * t) + wt * np.exp(-t / tau)) / (1 + wt**2)
    assert np.max(np.abs(result["out"] - exact)) < 1e-4


def test_pwl_inline_file_and_arrays(tmp_path) -> None:
    tau = 1e-3
    exact_times = np.linspace(0, 4e-3, 401)
    exact = _ramp_response(exact_times, tau, 1e-3)
    (tmp_path / "ramp.txt").write_text("# time value\n0 0\n1e-3 1\n2e-3 1\n")
    netlists = {
        "inline": "V1 in 0 PWL(0 0 1m 1 2m 1)",
        "file": "V1 in 0 PWL(file=ramp.txt)",
    }
    for label, source in netlists.items():
        path = tmp_path / f"{label}.cir"
        path.write_text(f"pwl {label}\n{source}\nR1 in out 1k\nC1 out 0 1u\n")
        result = transient(Circuit.from_spice(path), stop=4e-3, step=5e-6, nodes=["out"])
        assert np.max(np.abs(result.at(exact_times)["v(out)"] - exact)) < 1e-4, label
    base = Circuit.from_spice("pwl arrays\nV1 in 0 0\nR1 in out 1k\nC1 out 0 1u\n")
    result = transient(base, stop=4e-3, step=5e-6, nodes=["out"],
                       waveforms={"V1": ([0, 1e-3, 2e-3], [0, 1, 1])})
    assert np.max(np.abs(result.at(exact_times)["v(out)"] - exact)) < 1e-4


def _lambert_current(v: np.ndarray, saturation: float, vte: float, resistance: float) -> np.ndarray:
    from scipy.special import lambertw

    argument = saturation * resistance / vte * np.exp((v + saturation * resistance) / vte)
    return vte / resistance * np.real(lambertw(argument)) - saturation


def test_resistive_half_wave_rectifier_matches_lambert_w() -> None:
    netlist = """half-wave rectifier without charge storage
V1 in 0 SIN(0 5 50)
D1 in out DR
R1 out 0 1k
.model DR D(IS=2.52n N=1.752 RS=0.568)
"""
    result = transient(Circuit.from_spice(netlist), stop=40e-3, step=20e-6, nodes=["out", "in"])
    vte = 1.752 * THERMAL_VOLTAGE
    current = _lambert_current(result["in"], 2.52e-9, vte, 1000.568)
    exact = 1000 * current
    assert np.max(np.abs(result["out"] - exact)) < 1e-6


@pytest.mark.parametrize("method", METHODS)
def test_peak_detector_holds_with_an_exponential_decay(method: str) -> None:
    netlist = """peak detector
V1 in 0 SIN(0 5 1k)
D1 in out DP
C1 out 0 1u
R1 out 0 10k
.model DP D(IS=2.52n N=1.752 RS=0.568)
"""
    result = transient(Circuit.from_spice(netlist), stop=5e-3, step=1e-6, method=method,
                       nodes=["out", "in"])
    t, v, vin = result.time, result["out"], result["in"]
    tau = 10e3 * 1e-6
    # the last full period: from just after the maximum to where the diode conducts again
    window = (t > 3.2e-3) & (t < 4.2e-3)
    k_peak = np.flatnonzero(window)[np.argmax(v[window])]
    off = (t > t[k_peak] + 0.1e-3) & (vin < v - 0.3) & (t < 4.2e-3)
    ratio = v[off] / v[off][0]
    exact = np.exp(-(t[off] - t[off][0]) / tau)
    assert np.max(np.abs(ratio - exact)) < 1e-4
    assert 5 - 0.9 < v[k_peak] < 5 - 0.4


@pytest.mark.parametrize("uic", [True, False])
def test_initial_condition_discharge(uic: bool) -> None:
    # with uic the capacitor starts at .ic; without it the operating point holds the node
    # at the .ic value, then releases it: both discharge as exp(-t/RC)
    netlist = "ic\nV1 in 0 0\nR1 in out 1k\nC1 out 0 1u\n.ic v(out)=2\n"
    result = transient(Circuit.from_spice(netlist), stop=3e-3, step=10e-6, uic=uic, nodes=["out"])
    exact = 2 * np.exp(-result.time / 1e-3)
    assert abs(result["out"][0] - 2) < (1e-9 if uic else 1e-3)
    assert np.max(np.abs(result["out"] - exact)) < 5e-3


def test_capacitor_ic_with_uic_from_the_tran_card() -> None:
    netlist = "cap ic\nR1 out 0 1k\nC1 out 0 1u ic=1.5\n.tran 10u 2m uic\n"
    result = transient(Circuit.from_spice(netlist))
    assert result.metadata["uic"] is True
    assert np.max(np.abs(result["out"] - 1.5 * np.exp(-result.time / 1e-3))) < 5e-4


def test_inductor_ic_with_uic_sets_its_branch_current() -> None:
    # the inductor's ic= is its current (initial_condition_kind "current"): 2 mA from a through
    # L1 to ground returns through R1, so V(a) = -R i0 exp(-t R/L) (ngspice 39: -1.9998e-02 V at
    # its first point, 50 ns); the t = 0 point holds the uic node voltages (0 V), as ngspice
    # writes no t = 0 point with uic
    netlist = "rl ic\nL1 a 0 1m ic=2m\nR1 a 0 10\n.tran 1u 300u uic\n"
    result = transient(Circuit.from_spice(netlist), nodes=["a"])
    exact = -0.02 * np.exp(-result.time[1:] / 1e-4)
    assert abs(result["a"][1] - exact[0]) < 1e-6
    assert np.max(np.abs(result["a"][1:] - exact)) < 2e-5


def test_breakpoints_and_maximum_step() -> None:
    corners = [1e-3, 1.2e-3, 3.2e-3, 3.7e-3, 11e-3, 11.2e-3, 13.2e-3, 13.7e-3]
    netlist = "pulse\nV1 in 0 PULSE(0 1 1m 0.2m 0.5m 2m 10m)\nR1 in out 1k\nC1 out 0 100n\n"
    result = transient(Circuit.from_spice(netlist), stop=15e-3, step=50e-6, nodes=["out"])
    for corner in corners:
        assert np.min(np.abs(result.time - corner)) < 1e-15, corner
    steps = np.diff(result.time)
    assert steps.max() <= 50e-6 * (1 + 1e-9)
    limited = transient(Circuit.from_spice(netlist), stop=15e-3, step=50e-6, max_step=7e-6)
    assert np.diff(limited.time).max() <= 7e-6 * (1 + 1e-9)


def test_trapezoidal_and_bdf2_agree_and_converge() -> None:
    netlist = "rc\nV1 in 0 SIN(0 1 2k)\nR1 in out 1k\nC1 out 0 100n\n"
    results = [transient(Circuit.from_spice(netlist), stop=2e-3, step=5e-6, method=m, nodes=["out"])
               for m in METHODS]
    grid = np.linspace(0, 2e-3, 401)
    a, b = (r.at(grid)["v(out)"] for r in results)
    assert np.max(np.abs(a - b)) < 1e-3
    assert results[1].metadata["method"] == "bdf2"
