"""The a-priori test of ``bias="auto"`` (``batched_bias.ExactnessBound``) and its fallback.

A sample takes the nominal linearization only when it is proved to keep it: first by a bound
on its operating point from the affine DC model's residual at the nominal one (no solve), else
by two Newton steps.  Oracles: ``bias="per_sample"`` (every sample at its own operating point,
batched Newton), :func:`circuitlab.analysis.small_signal.linearize` of one sample at a time (a
Newton solve with every convergence aid, checked against ngspice in
tests/analysis/test_ac_limited_opamp_operating_point.py), and the device equations themselves.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from circuitlab.analysis.small_signal import batch_sample, linearize
from circuitlab.netlist.circuit import Circuit
from circuitlab.tolerance import batched_bias
from circuitlab.tolerance.batched_bias import EXACT_RTOL, bias_model, exactness_bound, nominal_is_exact
from circuitlab.tolerance.evaluators import AutoBiasEvaluator, MnaEvaluator, build_evaluator
from circuitlab.tolerance.metrics import F3db, GainDb
from circuitlab.tolerance.montecarlo import monte_carlo
from circuitlab.tolerance.sampling import as_tolerance_set

from support import DESIGNS

TOLERANCES = {"R*": "1%", "C*": "5%"}
SLIP = DESIGNS / "slip_stage" / "slip_stage.cir"
#: benchmarks/bench_mc_opamp.py's clipping stage: nominal output -13.4 V, a few % of the samples clip
CLIPPING = """inverting low-pass, gain -100, 1.6 kHz, TL074, 134 mV DC input
V1 in 0 dc 0.134 ac 1
R1 in m 1k
R2 m out 100k
C2 m out 1n
X1 0 m out TL074
.end
"""
#: a 1N4148 in series with the output, biased from 5 V: its conductance follows every resistor
DIODE = """series diode biased from 5 V through a divider
V1 in 0 dc 5 ac 1
R1 in a 1k
R2 a 0 10k
D1 a out D1N4148
R3 out 0 1k
C1 out 0 100n
.model D1N4148 D(Is=2.52n Rs=0.568 N=1.752 Cjo=4p M=0.4 tt=20n)
.end
"""
#: a 1N4148 across the signal, biased by a DC source of {dc} V through 1k
SHUNT_DIODE = """shunt diode near zero bias
V1 in 0 dc {dc} ac 1
R1 in a 1k
D1 a 0 D1N4148
R2 a out 1k
C1 out 0 1u
.model D1N4148 D(Is=2.52n Rs=0.568 N=1.752 Cjo=4p M=0.4 tt=20n)
.end
"""
#: an inverting summer balanced at 0 V output, gain {gain}: the bias moves with every resistor
BALANCED = """inverting summer balanced at 0 V output, TL074
V1 in 0 dc 1 ac 1
V2 neg 0 dc -1
R1 in m 10k
R3 neg m 10k
R2 m out {r2}
C2 m out 10n
X1 0 m out TL074
.end
"""


def _auto(circuit: Circuit, tolerances, node: str = "out") -> AutoBiasEvaluator:
    resolved = as_tolerance_set(tolerances).resolve(circuit)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        evaluator = build_evaluator(circuit, resolved, node=node, frequencies=np.array([1e3]), bias="auto")
    assert isinstance(evaluator, AutoBiasEvaluator)
    return evaluator


def _true_values(evaluator: AutoBiasEvaluator, factors: np.ndarray) -> dict:
    """The per-sample path's small-signal values (batched Newton to convergence)."""
    return batched_bias.small_signal_values(evaluator.model, factors)


def _truly_exact(evaluator: AutoBiasEvaluator, factors: np.ndarray) -> np.ndarray:
    values = _true_values(evaluator, factors)
    exact = np.ones(factors.shape[0], dtype=bool)
    for key, reference in evaluator.values.items():
        for name, value in values[key].items():
            exact &= np.abs(value - reference[name]) <= EXACT_RTOL * abs(reference[name])
    return exact


def _per_sample(circuit: Circuit, resolved, metric, factors: np.ndarray, node: str = "out") -> np.ndarray:
    """The metric of each sample alone, linearized at its own operating point (``linearize``)."""
    with warnings.catch_warnings():  # its nominal linearization is replaced sample by sample below
        warnings.simplefilter("ignore")
        evaluator = MnaEvaluator(circuit, resolved, node)
    values = []
    for row in factors:
        object.__setattr__(evaluator, "overrides",
                           linearize(batch_sample(circuit.flatten(resolved.values(row[None])), (0,))))
        values.append(float(metric.evaluate(evaluator, row[None])[0]))
    return np.array(values)


def test_slip_stage_every_sample_is_proved_without_a_solve_and_equals_the_per_sample_path(monkeypatch) -> None:
    """(a) The slip stage's operating point is ~0 for every sample (AC-coupled, no DC source):
    the bound proves all of them, the Newton check never runs, and every value equals the
    per-sample path's to 1e-9."""
    circuit = Circuit.from_spice(SLIP)
    metric = GainDb("out", frequency=10e3)

    def no_newton(*_args, **_kwargs):
        raise AssertionError("the a-priori test left a sample to the Newton check")

    with monkeypatch.context() as patch:
        patch.setattr(batched_bias, "_newton_check", no_newton)
        auto = monte_carlo(circuit, TOLERANCES, metric, n=20000, seed=4)
    assert auto.bias_samples == {"nominal": 20000, "per_sample": 0}
    exact = monte_carlo(circuit, TOLERANCES, metric, n=20000, seed=4, bias="per_sample")
    assert np.array_equal(auto.factors, exact.factors)
    assert np.allclose(auto.samples, exact.samples, rtol=1e-9, atol=0)
    resolved = as_tolerance_set(TOLERANCES).resolve(circuit)
    index = np.arange(0, 20000, 1000)
    reference = _per_sample(circuit, resolved, metric, auto.factors[index])
    assert np.allclose(auto.samples[index], reference, rtol=1e-9, atol=0)
    # the proof covers the diode behind the Sallen-Key output too (V(env) depends on D1)
    evaluator = _auto(circuit, TOLERANCES, node="env")
    assert "d1" in evaluator.values
    factors = evaluator.resolved.sample(4, 0, 4000)[0]
    assert exactness_bound(evaluator.model, evaluator.values).proves(evaluator.model, factors).all()


def test_clipping_stage_keeps_every_wrong_sample_off_the_nominal_path() -> None:
    """(b) At -13.4 V the input-stage slope is 1 - 9e-9 at nominal: nothing is proved a priori, the
    samples the nominal linearization gets wrong (the clipped ones) all take the per-sample path."""
    circuit = Circuit.from_spice(CLIPPING)
    metric = F3db("out", fstart=10.0, fstop=1e6, edge="last")
    evaluator = _auto(circuit, TOLERANCES)
    assert not exactness_bound(evaluator.model, evaluator.values).active
    auto = monte_carlo(circuit, TOLERANCES, metric, n=4000, seed=1)
    exact = monte_carlo(circuit, TOLERANCES, metric, n=4000, seed=1, bias="per_sample")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        once = monte_carlo(circuit, TOLERANCES, metric, n=4000, seed=1, bias="nominal")
    assert np.allclose(auto.samples, exact.samples, rtol=1e-9, atol=0)
    wrong = np.abs(once.samples / exact.samples - 1) > 1e-9
    assert 0 < wrong.sum() < 1000  # the clipped samples: the nominal path misses them
    rows = nominal_is_exact(evaluator.model, auto.factors, evaluator.values)
    assert not rows[wrong].any()
    assert auto.bias_samples == {"nominal": int(rows.sum()), "per_sample": int((~rows).sum())}


def test_a_diode_whose_bias_moves_is_never_taken_for_the_nominal_one() -> None:
    """(c) D1's current follows R1, R2, R3, so does its conductance: no sample is proved, every sample
    is solved at its own bias, and the result is the per-sample path's (the nominal one is not)."""
    circuit = Circuit.from_spice(DIODE)
    metric = GainDb("out", frequency=1e3)
    evaluator = _auto(circuit, TOLERANCES)
    assert "d1" in evaluator.values
    factors = evaluator.resolved.sample(2, 0, 3000)[0]
    assert not exactness_bound(evaluator.model, evaluator.values).proves(evaluator.model, factors).any()
    assert not _truly_exact(evaluator, factors).any()
    auto = monte_carlo(circuit, TOLERANCES, metric, n=3000, seed=2)
    exact = monte_carlo(circuit, TOLERANCES, metric, n=3000, seed=2, bias="per_sample")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        once = monte_carlo(circuit, TOLERANCES, metric, n=3000, seed=2, bias="nominal")
    assert auto.bias_samples == {"nominal": 0, "per_sample": 3000}
    assert np.allclose(auto.samples, exact.samples, rtol=1e-9, atol=0)
    assert np.mean(np.abs(once.samples - exact.samples) > 1e-9 * np.abs(exact.samples)) > 0.9
    resolved = as_tolerance_set(TOLERANCES).resolve(circuit)
    index = np.arange(0, 3000, 150)
    assert np.allclose(auto.samples[index], _per_sample(circuit, resolved, metric, auto.factors[index]),
                       rtol=1e-9, atol=0)


@pytest.mark.parametrize("netlist, tolerances, least", [
    (BALANCED.format(r2="10k"), {"R*": "20%", "C*": "5%"}, 1000),  # the bias moves around 0 V
    (BALANCED.format(r2="1Meg"), {"R*": "20%", "C*": "5%"}, 5),  # gain 100: most samples leave 0 V, many clip
    (SHUNT_DIODE.format(dc="3e-8"), {"R*": "5%", "C*": "5%"}, 1000),  # conductance moves by ~1e-12
    (SHUNT_DIODE.format(dc="1e-6"), {"R*": "5%", "C*": "5%"}, 20),  # ... by ~1e-10
])
def test_every_sample_the_bound_proves_keeps_the_nominal_values(netlist: str, tolerances, least: int) -> None:
    """Where the bias moves across the 1e-12 window, the bound proves part of the samples (at least
    ``least`` of 4000): each of them has, at its own operating point, the nominal path's values to
    EXACT_RTOL; the others are decided by the Newton check as before."""
    circuit = Circuit.from_spice(netlist)
    evaluator = _auto(circuit, tolerances)
    factors = evaluator.resolved.sample(3, 0, 4000)[0]
    bound = exactness_bound(evaluator.model, evaluator.values)
    proved = bound.proves(evaluator.model, factors)
    exact = _truly_exact(evaluator, factors)
    assert proved.sum() >= least and exact.sum() < factors.shape[0]
    assert not (proved & ~exact).any()
    rows = nominal_is_exact(evaluator.model, factors, evaluator.values)
    assert np.array_equal(rows, proved | batched_bias._newton_check(evaluator.model, factors, evaluator.values))
    assert not (rows & ~exact).any()
    # the independent oracle on a few proved samples: linearize() of that sample alone
    for i in np.flatnonzero(proved)[:5]:
        single = linearize(batch_sample(circuit.flatten(evaluator.resolved.values(factors[i:i + 1])), (0,)))
        for key, reference in evaluator.values.items():
            for name, value in reference.items():
                assert single[key][name] == pytest.approx(value, rel=2 * EXACT_RTOL, abs=0), (i, key, name)


def test_without_jacobian_ranges_the_newton_check_decides(monkeypatch) -> None:
    """A device with no entry in JACOBIAN_RANGES makes the bound prove nothing: every sample is checked
    by two Newton steps, with the classification of before."""
    circuit = Circuit.from_spice(BALANCED.format(r2="10k"))
    evaluator = _auto(circuit, {"R*": "20%", "C*": "5%"})
    factors = evaluator.resolved.sample(5, 0, 2000)[0]
    monkeypatch.setattr(batched_bias, "JACOBIAN_RANGES", {})
    fresh = bias_model(circuit, evaluator.resolved)
    assert not exactness_bound(fresh, evaluator.values).active
    rows = nominal_is_exact(fresh, factors, evaluator.values)
    assert np.array_equal(rows, batched_bias._newton_check(fresh, factors, evaluator.values))
    assert 0 < rows.sum() < factors.shape[0]


def _device(netlist: str, kind: str):
    system = bias_model(Circuit.from_spice(netlist), as_tolerance_set({"R*": "1%"}).resolve(
        Circuit.from_spice(netlist))).system
    d = next(d for d, device in enumerate(system.devices) if device.module.__name__.endswith(kind))
    return system, d


@pytest.mark.parametrize("kind, netlist, centres, widths", [
    ("opamp", BALANCED.format(r2="10k"), [(0.0, 0.0), (3e-6, 5.0), (-1e-5, 13.4), (2e-7, -13.6)],
     [(1e-7, 0.1), (1e-5, 0.2), (4e-6, 0.3)]),
    ("diode", DIODE, [(0.0,), (0.3,), (-0.1,), (0.6,)], [(1e-3,), (0.05,), (1e-9,)]),
])
def test_jacobian_ranges_enclose_the_device_equations(kind: str, netlist: str, centres, widths) -> None:
    """Inside a box, the device's own evaluate() stays within the ranges, and its small_signal hook
    stays between its values at the corners (the monotony the bound relies on)."""
    system, d = _device(netlist, kind)
    device = system.devices[d]
    module, p = device.module, system.parameters[d]
    ranges = batched_bias.JACOBIAN_RANGES[module.__name__]
    rng = np.random.default_rng(0)
    checked = 0
    for centre in centres:
        for width in widths:
            lo, hi = np.subtract(centre, width), np.add(centre, width)
            found = ranges(module, lo, hi, p)
            if found is None:  # refused (a diode box beyond vcrit, where pnjlim would act)
                assert kind == "diode" and hi[0] > p[module.P_VCRIT]
                continue
            g_lo, g_hi, cq_lo, cq_hi = found
            points = lo + (hi - lo) * rng.random((400, lo.size))
            points[:2] = [lo, hi]
            _c, g, cq = batched_bias._evaluate_points(module, points, p)
            scale = np.abs(g_hi) + np.abs(g_lo) + 1e-300
            assert np.all(g >= g_lo - 1e-15 * scale) and np.all(g <= g_hi + 1e-15 * scale)
            assert np.all(cq >= cq_lo - 1e-15 * np.abs(cq_lo)) and np.all(cq <= cq_hi + 1e-15 * np.abs(cq_hi))
            inside = batched_bias._device_values(system, d, g, cq)
            low = np.concatenate([g_lo.ravel(), cq_lo.ravel()])
            high = np.concatenate([g_hi.ravel(), cq_hi.ravel()])
            picks = np.array(np.meshgrid(*[[0, 1]] * low.size)).reshape(low.size, -1).T  # every corner
            cube = np.where(picks == 1, high, low)
            corners = batched_bias._device_values(system, d, cube[:, :g_lo.size].reshape((-1,) + g_lo.shape),
                                                  cube[:, g_lo.size:].reshape((-1,) + g_lo.shape))
            for name, values in inside.items():
                low, high = np.min(corners[name]), np.max(corners[name])
                margin = 1e-14 * (abs(low) + abs(high))
                assert np.all(values >= low - margin) and np.all(values <= high + margin), (name, centre, width)
            checked += 1
    assert checked >= 8
    if kind == "diode":  # beyond vcrit pnjlim may change a Newton step, below -0.25 V too: no ranges
        vcrit = p[module.P_VCRIT]
        assert ranges(module, np.array([vcrit - 0.01]), np.array([vcrit + 0.01]), p) is None
        assert ranges(module, np.array([-0.3]), np.array([-0.2]), p) is None
