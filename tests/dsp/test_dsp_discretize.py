"""Tests of circuitlab.dsp.discretize against independent oracles.

Oracles: scipy.signal.bilinear_zpk (Tustin without pre-warp), the exact
pre-warp property, step invariance (ZOH) and impulse invariance checked
against closed-form residue sums of the analog responses, scipy's
cont2discrete(method="foh"/"impulse") on low-order (b, a) models, and
hand-computed matched pole-zero ZPKs.
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
import scipy.signal as sig

from circuitlab.dsp.discretize import (
    METHODS,
    analog_frequency_response,
    analog_group_delay,
    compare_methods,
    discretize,
)
from circuitlab.errors import NumericalWarning, SpecificationError


def slip_stage_zpk() -> tuple[np.ndarray, np.ndarray, float]:
    """Thesis sec. 4.4.2 (R from its corners, C = 10 nF): H1 = s/(s+w1), Sallen-Key HP, gain 1 + R5/R4."""
    c = 10e-9
    w1 = 1 / (15e3 * c)
    r2, r3 = 12e3, 47e3
    w2 = 1 / (c * math.sqrt(r2 * r3))
    zeta = math.sqrt(r2 / r3)
    sk = np.roots([1, 2 * zeta * w2, w2**2])
    return np.zeros(3), np.concatenate([[-w1], sk]), 1 + 100e3 / 1.5e3


def residue_response(zeros, poles, gain, t, *, extra_pole_at_zero=False):
    """Closed-form impulse (or step, with the extra 1/s) response for simple poles.

    Returns (strictly proper part evaluated at t, direct term D).
    """
    zeros = np.asarray(zeros, complex)
    poles = np.asarray(poles, complex)
    if extra_pole_at_zero:
        poles = np.concatenate([poles, [0.0]])
    # remove cancelled (zero, pole) pairs at the origin
    zeros = list(zeros)
    poles = list(poles)
    while 0 in zeros and 0 in poles:
        zeros.remove(0)
        poles.remove(0)
    zeros = np.array(zeros, complex)
    poles = np.array(poles, complex)
    direct = gain if zeros.size == poles.size else 0.0
    total = np.zeros_like(np.asarray(t, float), dtype=complex)
    for i, p in enumerate(poles):
        others = np.delete(poles, i)
        # residue of H(s) - D at p: gain*prod(p - z)/prod(p - others)
        r = gain * np.prod(p - zeros) / np.prod(p - others)
        total = total + r * np.exp(p * np.asarray(t, float))
    return total.real, direct


# ---------------------------------------------------------------- tustin


@pytest.mark.parametrize("fs", [2_000.0, 50_000.0])
def test_tustin_matches_scipy_bilinear_zpk(fs):
    z, p, k = slip_stage_zpk()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumericalWarning)
        filt = discretize(z, p, k, fs, method="tustin")
    zr, pr, kr = sig.bilinear_zpk(z, p, k, fs)
    np.testing.assert_allclose(np.sort_complex(filt.z), np.sort_complex(zr), rtol=0, atol=1e-13)
    np.testing.assert_allclose(np.sort_complex(filt.p), np.sort_complex(pr), rtol=0, atol=1e-13)
    assert filt.k == pytest.approx(kr, rel=1e-12)


def test_tustin_high_order_matches_bilinear_zpk():
    # 16th-order analog Butterworth band-pass: kept in ZPK form throughout
    za, pa, ka = sig.butter(8, [2 * np.pi * 100, 2 * np.pi * 300], btype="bandpass", analog=True, output="zpk")
    filt = discretize(za, pa, ka, 5_000.0, method="tustin")
    zr, pr, kr = sig.bilinear_zpk(za, pa, ka, 5_000.0)
    f = np.linspace(10, 2400, 300)
    _, h_ref = sig.freqz_zpk(zr, pr, kr, worN=f, fs=5_000.0)
    np.testing.assert_allclose(filt.frequency_response(f), h_ref, rtol=1e-9, atol=1e-12)
    # and the SOS export gives the same response
    _, h_sos = sig.sosfreqz(filt.sos, worN=f, fs=5_000.0)
    np.testing.assert_allclose(h_sos, h_ref, rtol=1e-8, atol=1e-12)


@pytest.mark.parametrize("f0", [50.0, 670.16, 900.0, 990.0])
def test_tustin_prewarp_exact_at_prewarp_frequency(f0):
    z, p, k = slip_stage_zpk()
    fs = 2_000.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumericalWarning)
        filt = discretize(z, p, k, fs, method="tustin", prewarp=f0)
    hd = filt.frequency_response([f0])[0]
    ha = analog_frequency_response(z, p, k, [f0])[0]
    assert abs(hd - ha) <= 1e-9 * abs(ha)
    # without pre-warp the response at f0 differs (the property is not trivial)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumericalWarning)
        plain = discretize(z, p, k, fs, method="tustin")
    assert abs(plain.frequency_response([f0])[0] - ha) > 1e-4 * abs(ha)


def test_prewarp_with_other_method_raises():
    z, p, k = slip_stage_zpk()
    for method in ("zoh", "foh", "matched", "impulse"):
        with pytest.raises(SpecificationError, match="prewarp applies only"):
            discretize(z, p, k, 50_000.0, method=method, prewarp=1000.0)
    with pytest.raises(SpecificationError, match="gain_frequency applies only"):
        discretize(z, p, k, 50_000.0, method="tustin", gain_frequency=1000.0)
    with pytest.raises(SpecificationError, match="discontinuity_correction applies only"):
        discretize(z, p, k, 50_000.0, method="zoh", discontinuity_correction=False)
    with pytest.raises(SpecificationError, match="Nyquist"):
        discretize(z, p, k, 2_000.0, method="tustin", prewarp=1000.0)
    with pytest.raises(SpecificationError, match="unknown method"):
        discretize(z, p, k, 2_000.0, method="bilinear")  # type: ignore[arg-type]
    with pytest.raises(SpecificationError, match="conjugate"):
        discretize([], [-1 + 1j], 1.0, 100.0, method="zoh")
    with pytest.raises(SpecificationError, match="improper"):
        discretize([0, -1], [-2], 1.0, 100.0, method="matched")


# ---------------------------------------------------------------- zoh


@pytest.mark.parametrize("fs", [2_000.0, 50_000.0])
def test_zoh_is_step_invariant_slip_stage(fs):
    z, p, k = slip_stage_zpk()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumericalWarning)
        filt = discretize(z, p, k, fs, method="zoh")
    n = 200
    t = np.arange(n) / fs
    y_sp, direct = residue_response(z, p, k, t, extra_pole_at_zero=True)
    analog_step = y_sp + direct  # step response: D + sum residues (here D = 0 after cancellation)
    discrete_step = filt.step_response(n)
    assert np.max(np.abs(discrete_step - analog_step)) <= 1e-9 * np.max(np.abs(analog_step))


def test_zoh_step_invariance_high_order_lowpass():
    za, pa, ka = sig.butter(10, 2 * np.pi * 200, analog=True, output="zpk")
    fs = 4_000.0
    filt = discretize(za, pa, ka, fs, method="zoh")
    n = 400
    t = np.arange(n) / fs
    y_sp, _ = residue_response(za, pa, ka, t, extra_pole_at_zero=True)
    # step response of a strictly proper system: residues of H(s)/s including s = 0
    assert np.max(np.abs(filt.step_response(n) - y_sp)) <= 1e-8


def test_zoh_first_order_highpass_closed_form():
    wc = 2 * np.pi * 100.0
    fs = 1_000.0
    filt = discretize([0.0], [-wc], 1.0, fs, method="zoh")
    # (z - 1)/(z - exp(-wc T)) exactly
    np.testing.assert_allclose(filt.z, [1.0], rtol=0, atol=0)
    np.testing.assert_allclose(filt.p, [math.exp(-wc / fs)], rtol=1e-15)
    assert filt.k == pytest.approx(1.0, rel=1e-12)


# ---------------------------------------------------------------- impulse


def test_impulse_invariance_strictly_proper_matches_sampled_response():
    za, pa, ka = sig.butter(3, 2 * np.pi * 150, analog=True, output="zpk")
    fs = 3_000.0
    T = 1 / fs
    n = 300
    t = np.arange(n) * T
    h, _ = residue_response(za, pa, ka, t)
    plain = discretize(za, pa, ka, fs, method="impulse", discontinuity_correction=False)
    # third order: h(0+) = 0, so both conventions agree; T h(nT) for all n
    np.testing.assert_allclose(plain.impulse_response(n), T * h, rtol=0, atol=1e-10 * np.max(np.abs(T * h)))
    # and scipy.signal.cont2discrete(method="impulse") on the (low-order) (b, a) model
    b, a = sig.zpk2tf(za, pa, ka)
    bd, ad, _ = sig.cont2discrete((b, a), T, method="impulse")
    _, h_ref = sig.freqz(np.ravel(bd), ad, worN=np.linspace(1, 1400, 50), fs=fs)
    np.testing.assert_allclose(plain.frequency_response(np.linspace(1, 1400, 50)), h_ref, rtol=1e-8)


def test_impulse_invariance_first_order_jump_and_proper_direct_term():
    wc = 2 * np.pi * 50.0
    fs = 1_000.0
    T = 1 / fs
    n = 50
    t = np.arange(n) * T
    # low-pass wc/(s+wc): h(t) = wc exp(-wc t), jump at t = 0
    lp_corr = discretize([], [-wc], wc, fs, method="impulse")
    lp_plain = discretize([], [-wc], wc, fs, method="impulse", discontinuity_correction=False)
    h = wc * np.exp(-wc * t)
    expected = T * h
    np.testing.assert_allclose(lp_plain.impulse_response(n), expected, rtol=1e-12)
    expected_corr = expected.copy()
    expected_corr[0] /= 2
    np.testing.assert_allclose(lp_corr.impulse_response(n), expected_corr, rtol=1e-12)
    # the mid-point correction removes the O(T) DC-gain error: |H(1) - 1| is O((wc T)^2)
    assert abs(lp_corr.frequency_response([0.0])[0] - 1) < (wc * T) ** 2
    assert abs(lp_plain.frequency_response([0.0])[0] - 1) > 0.1 * wc * T
    # proper high-pass s/(s+wc) = 1 - wc/(s+wc): h = delta(t) - wc exp(-wc t)
    hp = discretize([0.0], [-wc], 1.0, fs, method="impulse")
    expected_hp = -T * wc * np.exp(-wc * t)
    expected_hp[0] = 1.0 - T * wc / 2
    np.testing.assert_allclose(hp.impulse_response(n), expected_hp, rtol=1e-12, atol=1e-15)


# ---------------------------------------------------------------- foh


@pytest.mark.parametrize(
    "system",
    ["slip", "butter_lowpass"],
)
def test_foh_matches_scipy_cont2discrete(system):
    if system == "slip":
        z, p, k = slip_stage_zpk()
        fs = 50_000.0
    else:
        z, p, k = sig.butter(4, 2 * np.pi * 300, analog=True, output="zpk")
        fs = 8_000.0
    filt = discretize(z, p, k, fs, method="foh")
    b, a = sig.zpk2tf(z, p, k)
    bd, ad, _ = sig.cont2discrete((b, a), 1 / fs, method="foh")
    f = np.geomspace(20, 0.45 * fs, 60)
    _, h_ref = sig.freqz(np.ravel(bd), ad, worN=f, fs=fs)
    np.testing.assert_allclose(filt.frequency_response(f), h_ref, rtol=1e-7)
    np.testing.assert_allclose(np.sort_complex(filt.p), np.sort_complex(np.roots(ad)), rtol=1e-9)


def test_foh_slip_stage_matches_high_precision_formula():
    """FOH = (z-1)^2/(T z) Z{H(s)/s^2}, evaluated with residues in 40-digit arithmetic."""
    mp = pytest.importorskip("mpmath")
    mp.mp.dps = 40
    w1 = 1 / (mp.mpf(15000) * mp.mpf("1e-8"))
    w2 = 1 / (mp.mpf("1e-8") * mp.sqrt(mp.mpf(12000) * 47000))
    zeta = mp.sqrt(mp.mpf(12000) / 47000)
    root = mp.sqrt(zeta**2 - 1 + 0j)
    poles = [-w1, w2 * (-zeta + root), w2 * (-zeta - root)]
    gain = 1 + mp.mpf(100000) / 1500
    fs = mp.mpf(50000)
    T = 1 / fs

    def exact(z):
        total = 0
        for i, p in enumerate(poles):
            residue = gain * p / mp.fprod([p - q for j, q in enumerate(poles) if j != i])
            total += residue / (z - mp.exp(p * T))
        return (z - 1) ** 2 / T * total

    f = np.geomspace(20, 0.45 * 50_000, 15)
    reference = np.array([complex(exact(mp.exp(2j * mp.pi * mp.mpf(x) / fs))) for x in f])
    z, p, k = slip_stage_zpk()
    filt = discretize(z, p, k, 50_000.0, method="foh")
    np.testing.assert_allclose(filt.frequency_response(f), reference, rtol=1e-11)
    assert np.sum(filt.z == 1.0) == 2  # (z - 1)^2 is an exact factor


# ---------------------------------------------------------------- matched


def test_matched_first_order_highpass_hand_computed():
    wc = 2 * np.pi * 100.0
    fs = 2_000.0
    T = 1 / fs
    filt = discretize([0.0], [-wc], 1.0, fs, method="matched")
    a = math.exp(-wc * T)
    assert filt.z.tolist() == [1.0]
    assert filt.p[0] == pytest.approx(a, rel=1e-15)
    # gain matched at Nyquist: |H(j pi fs)| = k * 2 / (1 + a)
    h_nyq = math.pi * fs / math.hypot(math.pi * fs, wc)
    assert filt.k == pytest.approx(h_nyq * (1 + a) / 2, rel=1e-12)
    assert np.all(np.isfinite(filt.frequency_response(np.linspace(0, 1000, 11))))
    assert filt.gain_frequency == pytest.approx(fs / 2)


def test_matched_third_order_highpass_hand_computed():
    za, pa, ka = sig.butter(3, 2 * np.pi * 200, btype="highpass", analog=True, output="zpk")
    fs = 4_000.0
    T = 1 / fs
    filt = discretize(za, pa, ka, fs, method="matched")
    np.testing.assert_array_equal(filt.z, np.ones(3))
    np.testing.assert_allclose(np.sort_complex(filt.p), np.sort_complex(np.exp(pa * T)), rtol=1e-15)
    h_nyq = abs(analog_frequency_response(za, pa, ka, [fs / 2])[0])
    k_hand = h_nyq * np.prod(np.abs(-1 - np.exp(pa * T))) / 2**3
    assert filt.k == pytest.approx(k_hand, rel=1e-12)
    assert filt.k > 0
    assert np.all(np.isfinite(filt.sos))


def test_matched_bandpass_gain_at_peak_or_user_frequency():
    f0, q = 100.0, 2.0
    w0 = 2 * np.pi * f0
    za, pa, ka = [0.0], np.roots([1, w0 / q, w0**2]), w0 / q  # peak gain 1 at f0
    fs = 2_000.0
    T = 1 / fs
    auto = discretize(za, pa, ka, fs, method="matched")
    assert sorted(auto.z.real.tolist()) == [-1.0, 1.0]  # zero at s = 0 -> 1, zero at inf -> -1
    assert auto.gain_frequency == pytest.approx(f0, rel=0.01)
    user = discretize(za, pa, ka, fs, method="matched", gain_frequency=f0)
    e = np.exp(1j * w0 * T)
    k_hand = 1.0 / abs((e - 1) * (e + 1) / np.prod(e - np.exp(pa * T)))
    assert user.k == pytest.approx(k_hand, rel=1e-12)
    assert abs(user.frequency_response([f0])[0]) == pytest.approx(1.0, rel=1e-12)
    with pytest.raises(SpecificationError, match="zero or infinite"):
        discretize(za, pa, ka, fs, method="matched", gain_frequency=0.0)


def test_matched_lowpass_dc_gain_and_delay_variant():
    za, pa, ka = sig.butter(4, 2 * np.pi * 50, analog=True, output="zpk")
    fs = 1_000.0
    plain = discretize(za, pa, ka, fs, method="matched")
    assert plain.gain_frequency == 0.0
    assert plain.frequency_response([0.0])[0].real == pytest.approx(1.0, rel=1e-12)
    np.testing.assert_array_equal(plain.z, -np.ones(4))
    delayed = discretize(za, pa, ka, fs, method="matched", matched_delay=True)
    assert delayed.z.size == 3
    assert delayed.impulse_response(3)[0] == 0.0  # strictly proper: one sample of delay
    assert delayed.frequency_response([0.0])[0].real == pytest.approx(1.0, rel=1e-12)


# ---------------------------------------------------------------- reports and warnings


def test_slip_stage_at_2khz_warns_about_nyquist():
    z, p, k = slip_stage_zpk()
    for method in METHODS:
        with pytest.warns(NumericalWarning) as record:
            discretize(z, p, k, 2_000.0, method=method)
        messages = [str(w.message) for w in record]
        assert any(
            "corner 1061 Hz is above the Nyquist frequency 1000 Hz of fs = 2000 Hz: "
            "no faithful discrete equivalent; simulate at a higher rate" in m
            for m in messages
        ), messages
        assert any("corner 670.2 Hz is above fs/4 = 500 Hz" in m for m in messages), messages


def test_slip_stage_at_50khz_is_faithful_without_warnings():
    z, p, k = slip_stage_zpk()
    with warnings.catch_warnings():
        warnings.simplefilter("error", NumericalWarning)
        comparison = compare_methods(z, p, k, 50_000.0, band=(200.0, 5_000.0), prewarp=1_000.0)
    for label in ("tustin", "tustin@1000Hz", "foh", "matched"):
        report = comparison.reports[label]
        assert report.max_magnitude_error_db < 0.05, (label, report.summary())
        assert report.max_phase_error_deg < 1.0, (label, report.summary())
        assert report.max_group_delay_error_s < 0.25 / 50_000.0, (label, report.summary())
    # at 2 kHz nothing is faithful over the band below Nyquist
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumericalWarning)
        slow = compare_methods(z, p, k, 2_000.0, band=(200.0, 900.0))
    assert min(r.max_magnitude_error_db for r in slow.reports.values()) > 1.0


def test_analog_response_and_group_delay_match_scipy_and_numerical_derivative():
    z, p, k = slip_stage_zpk()
    f = np.geomspace(10, 20_000, 500)
    _, h_ref = sig.freqs_zpk(z, p, k, worN=2 * np.pi * f)
    np.testing.assert_allclose(analog_frequency_response(z, p, k, f), h_ref, rtol=1e-12)
    w = 2 * np.pi * f
    phase = np.unwrap(np.angle(h_ref))
    numeric = -np.gradient(phase, w)
    np.testing.assert_allclose(analog_group_delay(z, p, f)[5:-5], numeric[5:-5], rtol=2e-3, atol=1e-9)
    filt = discretize(z, p, k, 50_000.0, method="matched")
    hd = filt.frequency_response(f)
    numeric_d = -np.gradient(np.unwrap(np.angle(hd)), w)
    np.testing.assert_allclose(filt.group_delay(f)[5:-5], numeric_d[5:-5], rtol=2e-3, atol=1e-9)


def test_error_report_band_validation_and_exports(tmp_path):
    z, p, k = slip_stage_zpk()
    filt = discretize(z, p, k, 50_000.0, method="tustin", prewarp=1_000.0)
    with pytest.raises(SpecificationError, match="Nyquist"):
        filt.error_report(band=(10.0, 25_000.0))
    report = filt.error_report(band=(100.0, 10_000.0), n=50)
    assert report.freqs.shape == (50,)
    # the report's maximum is the maximum of its own independent pieces
    ratio = filt.frequency_response(report.freqs) / analog_frequency_response(z, p, k, report.freqs)
    assert report.max_magnitude_error_db == pytest.approx(np.max(np.abs(20 * np.log10(np.abs(ratio)))), rel=1e-12)
    report.to_csv(tmp_path / "err.csv")
    data = np.loadtxt(tmp_path / "err.csv", delimiter=",", skiprows=1)
    assert data.shape == (50, 9)
    payload = json.loads(json.dumps(filt.to_json_dict()))
    assert payload["fs"] == 50_000.0 and len(payload["p"]) == 3 and len(payload["z"][0]) == 2
    rebuilt = np.array([complex(re, im) for re, im in payload["p"]])
    np.testing.assert_allclose(np.sort_complex(rebuilt), np.sort_complex(filt.p), rtol=1e-15)


@pytest.mark.parametrize("method", METHODS)
def test_sos_export_matches_zpk_response_including_delay(method):
    # strictly proper low-pass (zoh/impulse give fewer zeros than poles) and the slip stage
    za, pa, ka = sig.butter(4, 2 * np.pi * 300, analog=True, output="zpk")
    fs = 8_000.0
    filt = discretize(za, pa, ka, fs, method=method)
    f = np.linspace(0, 3_900, 80)
    _, h_sos = sig.sosfreqz(filt.sos, worN=f, fs=fs)
    np.testing.assert_allclose(h_sos, filt.frequency_response(f), rtol=1e-9, atol=1e-14)
    # time domain: sosfilt impulse response equals the inverse z-transform of the literal
    # ZPK, computed independently by scipy.signal.dimpulse on the same ZPK
    n = 64
    _, (h_ref,) = sig.dimpulse((filt.z, filt.p, filt.k, 1 / fs), n=n)
    np.testing.assert_allclose(filt.impulse_response(n), h_ref[:, 0], rtol=1e-9, atol=1e-14)


def test_origin_pole_zero_pair_is_cancelled():
    wc = 2 * np.pi * 10.0
    filt = discretize([0.0], [0.0, -wc], wc, 1_000.0, method="zoh")  # = wc/(s + wc)
    plain = discretize([], [-wc], wc, 1_000.0, method="zoh")
    f = np.array([0.0, 10.0, 300.0])
    np.testing.assert_allclose(filt.frequency_response(f), plain.frequency_response(f), rtol=1e-13)
    assert any("cancelled" in note for note in filt.notes)


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@st.composite
def stable_systems(draw):
    """Real stable systems with distinct poles, corners between 1 and 100 Hz; fs = 2 kHz."""
    n_real = draw(st.integers(0, 3))
    n_pairs = draw(st.integers(0 if n_real else 1, 2))
    corner = st.floats(1.0, 100.0)
    poles = [-2 * np.pi * draw(corner) * (1 + 0.01 * i) for i in range(n_real)]
    for i in range(n_pairs):
        w = 2 * np.pi * draw(corner) * (1 + 0.013 * i)
        zeta = draw(st.floats(0.1, 0.9))
        poles += [w * (-zeta + 1j * math.sqrt(1 - zeta**2)), w * (-zeta - 1j * math.sqrt(1 - zeta**2))]
    n_zero = draw(st.integers(0, n_real))  # real zeros only, never more than the poles
    zeros = [draw(st.sampled_from([0.0, -2 * np.pi * 3.0, 2 * np.pi * 40.0])) for _ in range(n_zero)]
    return np.array(zeros, float), np.array(poles, complex), draw(st.floats(0.1, 10.0))


@settings(max_examples=30, deadline=None)
@given(stable_systems())
def test_property_tustin_zoh_impulse_oracles(system):
    z, p, k = system
    fs = 2_000.0
    T = 1 / fs
    f = np.geomspace(0.5, 900.0, 40)
    tustin = discretize(z, p, k, fs, method="tustin")
    zr, pr, kr = sig.bilinear_zpk(z, p, k, fs)
    _, h_ref = sig.freqz_zpk(zr, pr, kr, worN=f, fs=fs)
    np.testing.assert_allclose(tustin.frequency_response(f), h_ref, rtol=1e-9, atol=1e-14)
    n = 300
    t = np.arange(n) * T
    step_sp, step_d = residue_response(z, p, k, t, extra_pole_at_zero=True)
    analog_step = step_sp + step_d
    zoh = discretize(z, p, k, fs, method="zoh")
    scale = max(np.max(np.abs(analog_step)), 1e-300)
    assert np.max(np.abs(zoh.step_response(n) - analog_step)) <= 1e-7 * scale
    imp_sp, direct = residue_response(z, p, k, t)
    impulse = discretize(z, p, k, fs, method="impulse", discontinuity_correction=False)
    expected = T * imp_sp
    expected[0] += direct
    assert np.max(np.abs(impulse.impulse_response(n) - expected)) <= 1e-7 * np.max(np.abs(expected))


def test_matched_gain_not_inflated_when_corners_exceed_nyquist():
    """Regression: with op-amp poles added (two zeros at infinity -> z = -1) the
    automatic gain frequency was the analog peak just below Nyquist, next to the
    double zero at z = -1, which inflated the response by ~100 dB elsewhere."""
    z, p, k = slip_stage_zpk()
    gbw = 2 * np.pi * 3e6
    p = np.concatenate([p, [-gbw / 67.67, -gbw * 6.3]])
    k = k * (gbw / 67.67) * gbw * 6.3
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumericalWarning)
        filt = discretize(z, p, k, 2_000.0, method="matched")
    f = np.linspace(10, 990, 200)
    analog_peak = np.max(np.abs(analog_frequency_response(z, p, k, f)))
    assert np.max(np.abs(filt.frequency_response(f))) <= 2 * analog_peak
    assert filt.gain_frequency <= 500.0
    h_match = filt.frequency_response([filt.gain_frequency])[0]
    assert abs(h_match) == pytest.approx(abs(analog_frequency_response(z, p, k, [filt.gain_frequency])[0]), rel=1e-12)


def _slip_stage_with_opamp_poles():
    z, p, k = slip_stage_zpk()
    gbw = 2 * np.pi * 3e6
    p = np.concatenate([p, [-gbw / 67.67, -gbw * 6.3]])
    return z, p, k * (gbw / 67.67) * gbw * 6.3


def test_matched_gain_sign_follows_the_low_frequency_asymptote():
    """Regression: the slip stage with op-amp poles at 2 kHz got k = -2.91 (the sign
    closest in phase at the 500 Hz matching frequency, next to corners above Nyquist),
    i.e. 179.7 deg of phase error at 1 Hz.  The sign now comes from the real-valued
    low-frequency asymptote c*s^m; at 100 kHz (faithful) nothing changes."""
    z, p, k = _slip_stage_with_opamp_poles()
    for fs in (2_000.0, 100_000.0):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NumericalWarning)
            filt = discretize(z, p, k, fs, method="matched")
        assert filt.k > 0
        assert any("low-frequency asymptote" in note for note in filt.notes), filt.notes
        f_match = filt.gain_frequency
        # magnitude still matched at the matching frequency
        assert abs(filt.frequency_response([f_match])[0]) == pytest.approx(
            abs(analog_frequency_response(z, p, k, [f_match])[0]), rel=1e-12)
        ratio = filt.frequency_response([1.0])[0] / analog_frequency_response(z, p, k, [1.0])[0]
        assert abs(math.degrees(np.angle(ratio))) < 30.0
        if fs == 100_000.0:
            # the old rule (sign of the smallest phase error at f_match) agrees here
            analog = analog_frequency_response(z, p, k, [f_match])[0]
            unit = filt.frequency_response([f_match])[0] / filt.k
            old_k = math.copysign(abs(analog / unit), (analog / unit).real)
            assert filt.k == pytest.approx(old_k, rel=1e-9)
            assert filt.k == pytest.approx(15.516662996922637, rel=1e-9)
