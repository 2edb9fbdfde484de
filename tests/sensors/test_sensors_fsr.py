"""Tests of circuitlab.sensors.fsr.

Oracles: closed forms written out here (not calling the module), sympy,
scipy.optimize / scipy.integrate run directly by the test, a nodal solve of the
bridge with numpy, and the numbers published in thesis Table 2.2.1.
"""

from __future__ import annotations

import itertools
import math
import warnings

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import quad
from scipy.optimize import least_squares

from circuitlab.errors import AnalysisError, CircuitlabError, NumericalWarning
from circuitlab.sensors import fsr

RW = 2200.0

# Table 2.2.1 as printed in the thesis (object, sensor, a, b, c, d, R2, RMSE, S_mean), typed
# in again here so that the module's copy is checked against the source text.
PUBLISHED = [
    ("tripod (human)", "thumb", -1.585, 4.267, -8542, -3.722, 0.9979, 0.0648, -0.37),
    ("tripod (human)", "index", -0.962, 4.211, -10760, -3.834, 0.9965, 0.064, -0.32),
    ("tripod (human)", "middle", -1.093, 3.725, -8591, -4.077, 0.999, 0.038, -0.40),
    ("tripod (robotic)", "thumb", 1.591, 2.5, 8155, -0.242, 0.9992, 0.0415, -0.37),
    ("tripod (robotic)", "index", 1.539, 1.538, 14110, 2.502, 0.9992, 0.0174, -0.17),
    ("tripod (robotic)", "middle", 1.528, 2.846, 4258, -1.941, 0.9937, 0.0693, -0.23),
    ("bipod", "thumb", 1.343, 1.692, 14250, 2.566, 0.9964, 0.0474, -0.22),
    ("bipod", "index", -2.691, 4.917, -5426, -3.901, 0.9991, 0.0335, -0.27),
]

# Rounding of the published figures: S_mean has two digits (±0.005 V/N); rounding a, b, d to
# three decimals and c to units moves S_mean by at most 0.0004 V/N (checked below).
ROUNDING_TOLERANCE = 0.005 + 0.0004

# Measured |computed - published| S_mean per row (V/N) with the tolerance asserted.  Rows
# marked "rounding" agree within ROUNDING_TOLERANCE; the others are documented discrepancies.
S_MEAN_FINDINGS = {
    ("tripod (human)", "thumb"): ("rounding", 0.0051),
    ("tripod (human)", "index"): ("discrepant", 0.0245),
    ("tripod (human)", "middle"): ("discrepant", 0.0330),
    ("tripod (robotic)", "thumb"): ("rounding", 0.0037),
    ("tripod (robotic)", "index"): ("discrepant", 0.0580),
    ("tripod (robotic)", "middle"): ("discrepant", 0.0175),
    ("bipod", "thumb"): ("rounding", 0.0001),
    ("bipod", "index"): ("discrepant", 0.0075),
}


def vout_closed_form(force, a, b, c, d, rw=RW):
    force = np.asarray(force, dtype=float)
    return c / (rw + 10.0**b * force**a) - d


def test_published_table_matches_thesis_text():
    rows = fsr.table_2_2_1()
    assert len(rows) == len(PUBLISHED)
    for row, expected in zip(rows, PUBLISHED):
        got = (row.object, row.sensor, row.a, row.b, row.c, row.d, row.r_squared, row.rmse, row.s_mean)
        assert got[:2] == expected[:2]
        np.testing.assert_allclose(got[2:], expected[2:], rtol=0, atol=0)


def test_thesis_text_contains_the_table_rows():
    from pathlib import Path

    text_path = Path(__file__).resolve().parents[3] / "shared" / "reference" / "romeo-2017-tactile-sensing-thesis.txt"
    if not text_path.exists():
        pytest.skip("thesis text not available")
    text = text_path.read_text(encoding="utf-8")
    for _, _, a, b, c, d, r2, rmse, _ in PUBLISHED:
        fragment = f"{a:g}\t{b:g}\t{c:g}\t{d:g}\t{r2:g}"
        assert fragment in text, fragment


def test_power_law_and_output_law_closed_form():
    force = np.geomspace(0.05, 20.0, 57).reshape(3, 19)
    for _, _, a, b, c, d, *_ in PUBLISHED:
        np.testing.assert_allclose(fsr.fsr_resistance(force, a, b), 10.0**b * force**a, rtol=1e-13)
        np.testing.assert_allclose(fsr.fsr_output(force, a, b, c, d), vout_closed_form(force, a, b, c, d), rtol=1e-13, atol=1e-13)
        assert fsr.fsr_output(force, a, b, c, d).shape == force.shape


def test_sensitivity_matches_sympy_derivative():
    f_sym, a_s, b_s, c_s, d_s, rw_s = sp.symbols("F a b c d Rw", real=True)
    vout = c_s / (rw_s + 10 ** (a_s * sp.log(f_sym, 10) + b_s)) - d_s
    derivative = sp.lambdify((f_sym, a_s, b_s, c_s, d_s, rw_s), sp.diff(vout, f_sym), "numpy")
    force = np.geomspace(0.2, 8.0, 31)
    for _, _, a, b, c, d, *_ in PUBLISHED:
        np.testing.assert_allclose(
            fsr.fsr_sensitivity(force, a, b, c, d), derivative(force, a, b, c, d, RW), rtol=1e-11
        )


def test_mirror_identity_is_exact():
    # Symbolic: c/(Rw + R) - d == -c/(Rw + Rw**2/R) - (d - c/Rw) for every R.
    r, rw, c, d = sp.symbols("R Rw c d", positive=True)
    assert sp.simplify(c / (rw + r) - d - (-c / (rw + rw**2 / r) - (d - c / rw))) == 0
    force = np.geomspace(0.2, 8.0, 101)
    for _, _, a, b, c_value, d_value, *_ in PUBLISHED:
        a2, b2, c2, d2 = fsr.mirror_parameters(a, b, c_value, d_value)
        assert (a2, c2) == (-a, -c_value)
        assert b2 == pytest.approx(2 * math.log10(RW) - b, abs=1e-14)
        assert d2 == pytest.approx(d_value - c_value / RW, abs=1e-14)
        np.testing.assert_allclose(
            vout_closed_form(force, a2, b2, c2, d2), vout_closed_form(force, a, b, c_value, d_value), rtol=0, atol=1e-12
        )
        back = fsr.FsrParameters(a, b, c_value, d_value).mirrored().mirrored()
        np.testing.assert_allclose(back.as_tuple(), (a, b, c_value, d_value), rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("row", PUBLISHED, ids=[f"{r[0]}-{r[1]}" for r in PUBLISHED])
def test_s_mean_column_of_table_2_2_1(row):
    obj, sensor, a, b, c, d, _, _, published = row
    low, high = 0.2, 8.0
    secant = (vout_closed_form(high, a, b, c, d) - vout_closed_form(low, a, b, c, d)) / (high - low)
    # Mean of the derivative over [0.2, 8] N (uniform in force) equals the secant.
    derivative = lambda f: -c * a * 10.0**b * f ** (a - 1) / (RW + 10.0**b * f**a) ** 2
    mean_derivative = quad(derivative, low, high, epsabs=1e-13, epsrel=1e-12, limit=200)[0] / (high - low)
    assert mean_derivative == pytest.approx(float(secant), rel=1e-9)
    assert fsr.mean_sensitivity(a, b, c, d) == pytest.approx(float(secant), rel=1e-12)

    kind, tolerance = S_MEAN_FINDINGS[(obj, sensor)]
    difference = abs(float(secant) - published)
    assert difference <= tolerance, (obj, sensor, float(secant), published)
    if kind == "rounding":
        assert difference <= ROUNDING_TOLERANCE
    else:  # the documented discrepancy is real: larger than all rounding can explain
        assert difference > ROUNDING_TOLERANCE


def test_parameter_rounding_moves_s_mean_by_less_than_0p0004():
    for _, _, a, b, c, d, *_ in PUBLISHED:
        nominal = fsr.mean_sensitivity(a, b, c, d)
        corners = [
            fsr.mean_sensitivity(a + sa * 5e-4, b + sb * 5e-4, c + sc * 0.5, d + sd * 5e-4)
            for sa, sb, sc, sd in itertools.product((-1, 1), repeat=4)
        ]
        assert max(abs(x - nominal) for x in corners) < 4e-4


def test_agreement_function_reports_the_same_figures():
    agreement = fsr.table_2_2_1_agreement()
    for item, (obj, sensor, a, b, c, d, _, _, published) in zip(agreement, PUBLISHED):
        secant = float((vout_closed_form(8.0, a, b, c, d) - vout_closed_form(0.2, a, b, c, d)) / 7.8)
        assert item.s_mean == pytest.approx(secant, rel=1e-12)
        assert item.relative_error == pytest.approx((secant - published) / abs(published), rel=1e-12)
        assert item.physical.a < 0


def test_table_2_2_1_vout_at_0p2_near_3p8_and_falling():
    """Table 2.2.1 rows in eq. 2.2 (Rw = 2.2 kΩ): Vout(0.2 N) ≈ 3.7-3.9 V, falling with force.

    Found: every row falls with force over 0.2-8 N and has Vout(0.2 N) in
    [3.68, 3.91] V (3.7-3.9 V after rounding to 0.1 V); read strictly (3.7 <= V
    <= 3.9) only the tripod-human middle, tripod-robotic middle and bipod thumb
    rows satisfy it.
    """
    force = np.geomspace(0.2, 8.0, 4001)
    strict = set()
    for obj, sensor, a, b, c, d, *_ in PUBLISHED:
        v = vout_closed_form(force, a, b, c, d)
        assert np.all(np.diff(v) < 0), (obj, sensor)
        assert 3.68 <= v[0] <= 3.91, (obj, sensor, v[0])
        assert round(float(v[0]), 1) in (3.7, 3.8, 3.9)
        if 3.7 <= v[0] <= 3.9:
            strict.add((obj, sensor))
    assert strict == {("tripod (human)", "middle"), ("tripod (robotic)", "middle"), ("bipod", "thumb")}
    flags = {(t.row.object, t.row.sensor): (t.vout_low_in_band, t.falls_with_force) for t in fsr.table_2_2_1_agreement()}
    assert {key for key, (band, _) in flags.items() if band} == strict
    assert all(falls for _, falls in flags.values())


# --------------------------------------------------------------------------- fitting


def numeric_jacobian(params, force):
    params = np.asarray(params, dtype=float)
    columns = []
    for k in range(4):
        step = 1e-6 * max(abs(params[k]), 1.0)
        up, down = params.copy(), params.copy()
        up[k] += step
        down[k] -= step
        columns.append((vout_closed_form(force, *up) - vout_closed_form(force, *down)) / (2 * step))
    return np.column_stack(columns)


def test_fit_recovers_noiseless_parameters():
    true = (-1.585, 4.267, -8542.0, -3.722)
    force = np.linspace(0.2, 8.0, 80)
    fit = fsr.fit_calibration(force, vout_closed_form(force, *true), constrain_a_negative=True)
    np.testing.assert_allclose(fit.parameters.as_tuple(), true, rtol=1e-6)
    assert fit.r_squared == pytest.approx(1.0, abs=1e-12)
    assert fit.rmse < 1e-8


def test_fit_recovers_parameters_within_noise_derived_tolerances():
    true = np.array([-1.093, 3.725, -8591.0, -4.077])  # tripod human middle
    sigma = 0.02
    rng = np.random.default_rng(20170716)
    force = np.linspace(0.2, 8.0, 150)
    vout = vout_closed_form(force, *true) + rng.normal(0.0, sigma, force.size)
    fit = fsr.fit_calibration(force, vout, constrain_a_negative=True)

    # Asymptotic covariance at the true parameters, computed here from a finite-difference Jacobian.
    jac = numeric_jacobian(true, force)
    covariance = sigma**2 * np.linalg.inv(jac.T @ jac)
    standard_errors = np.sqrt(np.diag(covariance))
    assert np.all(np.abs(np.array(fit.parameters.as_tuple()) - true) <= 4.0 * standard_errors)
    # The reported covariance agrees with the asymptotic one (s² estimates σ², J at the fit).
    np.testing.assert_allclose(fit.standard_errors, standard_errors, rtol=0.35)
    expected_correlation = covariance / np.outer(standard_errors, standard_errors)
    np.testing.assert_allclose(fit.correlation, expected_correlation, atol=0.02)
    # Curve: within 4 standard errors of the prediction at every force.
    grid = np.linspace(0.2, 8.0, 300)
    jac_grid = numeric_jacobian(true, grid)
    curve_sigma = np.sqrt(np.einsum("ij,jk,ik->i", jac_grid, covariance, jac_grid))
    assert np.all(np.abs(fit.predict(grid) - vout_closed_form(grid, *true)) <= 4.0 * curve_sigma)
    # RMSE (Matlab convention, n - 4 dof) estimates sigma: chi-square bound at ~4 sigma.
    dof = force.size - 4
    assert abs(fit.rmse / sigma - 1.0) <= 4.0 / math.sqrt(2 * dof)
    residual = vout - vout_closed_form(force, *fit.parameters.as_tuple())
    assert fit.rmse == pytest.approx(math.sqrt(np.sum(residual**2) / dof), rel=1e-10)
    assert fit.r_squared == pytest.approx(1 - np.sum(residual**2) / np.sum((vout - vout.mean()) ** 2), rel=1e-12)
    assert fit.s_mean == pytest.approx(
        float((vout_closed_form(8.0, *fit.parameters.as_tuple()) - vout_closed_form(0.2, *fit.parameters.as_tuple())) / 7.8),
        rel=1e-12,
    )
    assert fit.identifiable and fit.locally_identifiable and fit.constrained
    assert fit.a < 0


def test_published_positive_a_row_has_an_equally_good_negative_a_fit():
    """Non-identifiability: data from tripod-robotic thumb (a = +1.591) are fitted by both signs."""
    row = PUBLISHED[3]
    a, b, c, d = row[2:6]
    rng = np.random.default_rng(4)
    force = np.linspace(0.2, 8.0, 120)
    vout = vout_closed_form(force, a, b, c, d) + rng.normal(0.0, 0.0415, force.size)

    with pytest.warns(NumericalWarning, match="sign of a not identifiable"):
        fit = fsr.fit_calibration(force, vout)
    assert fit.sign_ambiguous and not fit.identifiable
    assert fit.rmse_positive_a == pytest.approx(fit.rmse_negative_a, rel=1e-6)
    assert fit.a < 0  # the physical choice on a tie
    assert "sign of a not identifiable" in fit.diagnosis

    # Independent check with scipy directly: start at the published a > 0 row and at its a < 0
    # mirror, each kept on its side by bounds; both reach the same residual.
    def residual(p):
        return vout_closed_form(force, *p) - vout

    mirror = (-a, 2 * math.log10(RW) - b, -c, d - c / RW)
    kwargs = dict(method="trf", x_scale=[1, 1, 1e4, 1], xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=5000)
    positive = least_squares(residual, [a, b, c, d], bounds=([1e-6, -np.inf, -np.inf, -np.inf], np.inf), **kwargs)
    negative = least_squares(residual, mirror, bounds=(-np.inf, [-1e-6, np.inf, np.inf, np.inf]), **kwargs)
    assert positive.x[0] > 0 > negative.x[0]
    assert np.sum(positive.fun**2) == pytest.approx(np.sum(negative.fun**2), rel=1e-8)
    dof = force.size - 4
    assert fit.rmse == pytest.approx(math.sqrt(np.sum(negative.fun**2) / dof), rel=1e-6)

    with warnings.catch_warnings():
        warnings.simplefilter("error", NumericalWarning)
        constrained = fsr.fit_calibration(force, vout, constrain_a_negative=True)
    assert constrained.a < 0 and constrained.identifiable
    # The constrained fit is the mirror of the a > 0 solution: same curve.
    grid = np.linspace(0.2, 8.0, 50)
    np.testing.assert_allclose(constrained.predict(grid), vout_closed_form(grid, *positive.x), atol=1e-6)
    np.testing.assert_allclose(
        constrained.parameters.as_tuple(),
        (-positive.x[0], 2 * math.log10(RW) - positive.x[1], -positive.x[2], positive.x[3] - positive.x[2] / RW),
        rtol=1e-4,
    )


def test_fit_flags_local_non_identifiability_when_rfsr_much_larger_than_rw():
    # R from 5 MOhm to 125 kOhm >> Rw: c/(Rw + R) ~ c·10^-b·F^-a, so b and c merge.
    true = (-1.0, 6.0, -3.0e5, -3.8)
    rng = np.random.default_rng(11)
    force = np.linspace(0.2, 8.0, 100)
    vout = vout_closed_form(force, *true) + rng.normal(0.0, 0.01, force.size)
    with pytest.warns(NumericalWarning, match="locally NOT identifiable"):
        fit = fsr.fit_calibration(force, vout, constrain_a_negative=True)
    assert not fit.locally_identifiable and not fit.identifiable
    assert abs(fit.correlation[1, 2]) > 0.999
    # The combination that is identifiable, c·10^-b, is recovered.
    assert fit.c * 10.0 ** (-fit.b) == pytest.approx(true[2] * 10.0 ** (-true[1]), rel=0.05)


def test_fit_rejects_bad_input():
    force = np.linspace(0.2, 8.0, 10)
    with pytest.raises(AnalysisError):
        fsr.fit_calibration(force, force[:-1])
    with pytest.raises(AnalysisError):
        fsr.fit_calibration(np.r_[-1.0, force[1:]], force)
    with pytest.raises(AnalysisError):
        fsr.fit_calibration(force[:3], force[:3])
    with pytest.raises(AnalysisError):
        fsr.fit_calibration(force, np.ones_like(force))
    with pytest.raises(TypeError):
        fsr.fit_calibration(force, force, unknown_option=1)  # type: ignore[call-arg]
    with pytest.raises(CircuitlabError):
        fsr.fit_calibration(force, force, rw=-5.0)


# --------------------------------------------------------------------------- hysteresis


def hysteresis_cycle(h, load_points, unload_points, f0=0.2, f1=8.0):
    """Closed-form cycle: f(F) = 4 - 0.4 F  ±  h/2 · sin(pi (F - f0)/(f1 - f0)).

    The branches differ by h·sin(...), maximal (h) at mid-range; the bump's slope
    (h/2·pi/7.8) is far below 0.4 V/N, so the extremes of Vout are at f0 and f1 and
    full scale is 0.4·(f1 - f0).
    """
    base = lambda f: 4.0 - 0.4 * f
    bump = lambda f: 0.5 * h * np.sin(np.pi * (f - f0) / (f1 - f0))
    load = np.linspace(f0, f1, load_points)
    unload = np.geomspace(f1, f0, unload_points)  # decreasing force, other spacing
    unload[0], unload[-1] = f1, f0
    return load, base(load) + bump(load), unload, base(unload) - bump(unload)


@pytest.mark.parametrize("percent_target", [2.3, 11.5])
def test_hysteresis_closed_form(percent_target):
    full_scale = 0.4 * 7.8
    h = percent_target / 100 * full_scale
    load_f, load_v, unload_f, unload_v = hysteresis_cycle(h, 401, 333)
    result = fsr.hysteresis(load_f, load_v, unload_f, unload_v)
    # Linear-interpolation error of each branch <= spacing²/8 · max|bump''|.
    curvature = 0.5 * h * (np.pi / 7.8) ** 2
    spacing = max(np.max(np.diff(load_f)), np.max(-np.diff(unload_f)))
    bound = 2 * spacing**2 / 8 * curvature
    assert result.full_scale == pytest.approx(full_scale, rel=1e-12)
    assert abs(result.max_difference - h) <= bound
    assert abs(result.percent - percent_target) <= 100 * bound / full_scale
    assert result.force_at_max == pytest.approx(4.1, abs=2 * spacing)
    assert fsr.hysteresis_percent(load_f, load_v, unload_f, unload_v) == result.percent


def test_hysteresis_exact_when_peak_is_sampled_and_order_does_not_matter():
    h = 0.3
    load_f = np.linspace(0.2, 8.0, 79)  # contains 4.1, the mid-range force
    base = 4.0 - 0.4 * load_f
    bump = 0.5 * h * np.sin(np.pi * (load_f - 0.2) / 7.8)
    permutation = np.random.default_rng(0).permutation(load_f.size)
    result = fsr.hysteresis(load_f[permutation], (base + bump)[permutation], load_f[::-1], (base - bump)[::-1])
    assert result.max_difference == pytest.approx(h, rel=1e-12)
    assert result.percent == pytest.approx(100 * h / (0.4 * 7.8), rel=1e-12)


def test_hysteresis_uses_overlap_only_and_rejects_disjoint_branches():
    # Linear branches with offset growing with force: the max is at the top of the overlap.
    load_f = np.linspace(0.0, 6.0, 13)
    unload_f = np.linspace(8.0, 1.0, 15)
    load_v = 4.0 - 0.4 * load_f
    unload_v = 4.0 - 0.4 * unload_f - 0.01 * unload_f
    result = fsr.hysteresis(load_f, load_v, unload_f, unload_v)
    assert result.overlap == (1.0, 6.0)
    assert result.max_difference == pytest.approx(0.06, rel=1e-12)
    full_scale = max(load_v.max(), unload_v.max()) - min(load_v.min(), unload_v.min())
    assert result.percent == pytest.approx(100 * 0.06 / full_scale, rel=1e-12)
    with pytest.raises(AnalysisError):
        fsr.hysteresis([0.0, 1.0], [1.0, 2.0], [2.0, 3.0], [1.0, 2.0])


# --------------------------------------------------------------------------- bridge


def bridge_numeric(r_fsr, supply, gain, rw, topology, reference_ratio, offset):
    """Nodal analysis of the bridge: conductance matrix for (v_sense, v_ref), solved by numpy."""
    r_top, r_bottom = (r_fsr, rw) if topology == "fsr_top" else (rw, r_fsr)
    ref_top, ref_bottom = 1.0 - reference_ratio, reference_ratio  # any common scale
    conductance = np.array([[1 / r_top + 1 / r_bottom, 0.0], [0.0, 1 / ref_top + 1 / ref_bottom]])
    injection = np.array([supply / r_top, supply / ref_top])
    v_sense, v_ref = np.linalg.solve(conductance, injection)
    return gain * (v_ref - v_sense) + offset


@pytest.mark.parametrize("topology", ["fsr_top", "fsr_bottom"])
def test_symbolic_bridge_constants_match_numeric_bridge(topology):
    rng = np.random.default_rng(5)
    for _ in range(25):
        supply = rng.uniform(0.5, 12.0)
        gain = rng.uniform(0.5, 10.0)
        rw = 10 ** rng.uniform(2.5, 4.5)
        k = rng.uniform(0.1, 0.9)
        offset = rng.uniform(-2.0, 2.0)
        c, d = fsr.bridge_constants(supply, gain, rw, topology=topology, reference_ratio=k, output_offset=offset)
        for r_fsr in 10 ** rng.uniform(1.0, 7.0, 5):
            direct = bridge_numeric(r_fsr, supply, gain, rw, topology, k, offset)
            assert c / (rw + r_fsr) - d == pytest.approx(direct, rel=1e-12, abs=1e-12 * supply * gain)
            assert float(
                fsr.bridge_output(r_fsr, supply, gain, rw, topology=topology, reference_ratio=k, output_offset=offset)
            ) == pytest.approx(direct, rel=1e-12, abs=1e-12 * supply * gain)
        # Hand-derived closed forms stated in the docstring.
        if topology == "fsr_top":
            assert c == pytest.approx(-gain * supply * rw, rel=1e-14)
            assert d == pytest.approx(-gain * k * supply - offset, rel=1e-12, abs=1e-14)
        else:
            assert c == pytest.approx(gain * supply * rw, rel=1e-14)
            assert d == pytest.approx(gain * (1 - k) * supply - offset, rel=1e-12, abs=1e-14)


def test_symbolic_derivation_is_exact():
    derivation = fsr.derive_bridge_constants("fsr_top")
    s = derivation.symbols
    assert sp.simplify(derivation.vout - (derivation.c / (s["Rw"] + s["R_FSR"]) - derivation.d)) == 0
    assert sp.simplify(derivation.c + s["G"] * s["Vs"] * s["Rw"]) == 0
    with pytest.raises(AnalysisError):
        fsr.derive_bridge_constants("fsr_left")  # type: ignore[arg-type]


def test_implied_bridge_from_published_rows():
    row = fsr.table_2_2_1()[0]  # tripod human thumb: c = -8542, d = -3.722
    inference = fsr.implied_bridge(row.parameters(), gain=2.0)
    assert inference.topology == "fsr_top"
    assert inference.supply_gain_product == pytest.approx(8542 / 2200, rel=1e-12)
    assert inference.supply == pytest.approx(8542 / 2200 / 2, rel=1e-12)  # 1.94 V
    assert inference.reference_ratio == pytest.approx(3.722 / (8542 / 2200), rel=1e-12)  # 0.959
    assert inference.equal_arm_d == pytest.approx(-0.5 * 8542 / 2200, rel=1e-12)
    assert inference.output_offset == pytest.approx(3.722 - 0.5 * 8542 / 2200, rel=1e-12)
    # With those, the bridge reproduces the row's c and d.
    c, d = fsr.bridge_constants(inference.supply, 2.0, 2200.0, reference_ratio=0.5, output_offset=inference.output_offset)
    assert (c, d) == (pytest.approx(row.c, rel=1e-12), pytest.approx(row.d, rel=1e-12))

    # a > 0 row: the mirror is used; tripod robotic thumb c = 8155 -> physical c = -8155.
    robotic = fsr.implied_bridge(fsr.table_2_2_1()[3].parameters(), gain=2.0)
    assert robotic.physical.c == -8155.0 and robotic.topology == "fsr_top"
    assert robotic.physical.d == pytest.approx(-0.242 - 8155 / 2200, rel=1e-12)
    # Finding: no row is consistent with an equal-arm bridge without offset (k = 0.5).
    for r in fsr.table_2_2_1():
        assert abs(fsr.implied_bridge(r.parameters()).reference_ratio - 0.5) > 0.1


# --------------------------------------------------------------------------- current


def test_current_density_closed_form_and_constants():
    area_fsr400_cm2 = math.pi * (0.508 / 2) ** 2
    area_fsr402_cm2 = math.pi * (1.468 / 2) ** 2
    assert fsr.FSR400_ACTIVE_AREA_M2 * 1e4 == pytest.approx(area_fsr400_cm2, rel=1e-12)
    assert fsr.FSR402_ACTIVE_AREA_M2 * 1e4 == pytest.approx(area_fsr402_cm2, rel=1e-12)
    r = np.array([0.0, 685.0, 2200.0, 1e6])
    expected = 1e3 * 3.6 / (2200.0 + r) / area_fsr400_cm2
    np.testing.assert_allclose(fsr.fsr_current_density(3.6, 2200.0, r, fsr.FSR400_ACTIVE_AREA_M2), expected, rtol=1e-12)
    # 3.6 V across 2.2 kOhm into an FSR 400 at high force: 8.1 mA/cm², above the 1 mA/cm² limit.
    assert float(fsr.fsr_current_density(3.6, 2200.0, 0.0, fsr.FSR400_ACTIVE_AREA_M2)) > fsr.FSR_MAX_CURRENT_DENSITY_MA_PER_CM2
    with pytest.raises(AnalysisError):
        fsr.fsr_current_density(3.6, 2200.0, 0.0, 0.0)


def test_fit_to_csv_and_plot(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    true = (-2.691, 4.917, -5426.0, -3.901)
    force = np.linspace(0.2, 8.0, 30)
    vout = vout_closed_form(force, *true) + np.random.default_rng(9).normal(0.0, 0.01, force.size)
    fit = fsr.fit_calibration(force, vout, constrain_a_negative=True)
    path = tmp_path / "fit.csv"
    fit.to_csv(str(path))
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(data[:, 0], force)
    np.testing.assert_array_equal(data[:, 1], vout)
    np.testing.assert_allclose(data[:, 2], vout_closed_form(force, *fit.parameters.as_tuple()), rtol=1e-15)
    ax = fit.plot().axes[0]
    assert len(ax.lines) == 2


@pytest.mark.parametrize("row", PUBLISHED, ids=[f"{r[0]}-{r[1]}" for r in PUBLISHED])
def test_constrained_fit_of_each_published_curve_returns_its_physical_form(row):
    a, b, c, d = row[2:6]
    force = np.geomspace(0.2, 8.0, 60)
    vout = vout_closed_form(force, a, b, c, d)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumericalWarning)
        fit = fsr.fit_calibration(force, vout, constrain_a_negative=True)
        free = fsr.fit_calibration(force, vout)
    physical = (a, b, c, d) if a < 0 else (-a, 2 * math.log10(RW) - b, -c, d - c / RW)
    np.testing.assert_allclose(fit.parameters.as_tuple(), physical, rtol=1e-5)
    assert fit.rmse < 1e-7
    assert free.sign_ambiguous and free.a < 0  # both signs reach the noiseless curve


def test_initial_guess_is_used_and_validated():
    true = (-1.093, 3.725, -8591.0, -4.077)
    force = np.linspace(0.2, 8.0, 40)
    vout = vout_closed_form(force, *true)
    fit = fsr.fit_calibration(force, vout, constrain_a_negative=True, initial=(-1.0, 3.7, -8000.0, -4.0))
    np.testing.assert_allclose(fit.parameters.as_tuple(), true, rtol=1e-6)
    with pytest.raises(AnalysisError):
        fsr.fit_calibration(force, vout, initial=(0.0, 1.0, 1.0, 1.0))
    with pytest.raises(AnalysisError):
        fsr.fit_calibration(force, vout, initial=(1.0, 1.0))
