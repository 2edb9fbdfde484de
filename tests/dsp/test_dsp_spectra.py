"""Tests of circuitlab.dsp.spectra against scipy.signal, Parseval and eq. 2.3-2.5."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal as sig

from circuitlab.dsp.spectra import band_energy, spectrogram, suggest_band, welch_psd
from circuitlab.errors import SpecificationError


@pytest.fixture(scope="module")
def noisy_channels():
    rng = np.random.default_rng(7)
    fs = 2_000.0
    t = np.arange(20_000) / fs
    x = rng.normal(0, 0.1, (3, t.size))
    x[0] += 0.5 * np.sin(2 * np.pi * 123.0 * t)
    x[1] += 0.2 * np.sin(2 * np.pi * 400.0 * t) + 0.3
    return fs, x


@pytest.mark.parametrize("nperseg", [128, 160, 257])
@pytest.mark.parametrize("scaling", ["density", "spectrum"])
def test_welch_matches_scipy(noisy_channels, nperseg, scaling):
    fs, x = noisy_channels
    ours = welch_psd(x, fs, nperseg=nperseg, scaling=scaling)
    f_ref, p_ref = sig.welch(x, fs, window="hamming", nperseg=nperseg, noverlap=nperseg // 2,
                             detrend="constant", scaling=scaling, axis=-1)
    np.testing.assert_allclose(ours.freqs, f_ref, rtol=1e-12)
    np.testing.assert_allclose(ours.psd, p_ref, rtol=1e-10)
    assert ours.psd.shape == (3, f_ref.size)


def test_single_channel_keeps_channel_axis_and_window_seconds():
    rng = np.random.default_rng(1)
    x = rng.normal(size=5_000)
    ours = welch_psd(x, 380.0, window_seconds=0.1)  # 38 samples
    assert ours.nperseg == 38 and ours.noverlap == 19
    assert ours.psd.shape == (1, 20)
    _, p_ref = sig.welch(x, 380.0, window="hamming", nperseg=38, noverlap=19)
    np.testing.assert_allclose(ours.psd[0], p_ref, rtol=1e-10)


def test_thesis_scaling_is_eq_2_3_to_2_5_literally():
    """Direct loop over eq. 2.3 (1/sqrt(n) DFT), 2.4 (/sum w^2) and 2.5 (mean over N)."""
    rng = np.random.default_rng(3)
    x = rng.normal(size=1_000)
    n = 64
    ours = welch_psd(x, 1_000.0, nperseg=n, scaling="thesis", detrend=False)
    w = sig.get_window("hamming", n)
    step = n // 2
    starts = range(0, x.size - n + 1, step)
    omega = np.arange(n // 2 + 1) / n
    t = np.arange(1, n + 1)
    total = np.zeros(omega.size)
    count = 0
    for s in starts:
        segment = x[s:s + n]
        d = np.array([np.sum(w * segment * np.exp(-2j * np.pi * om * t)) for om in omega]) / np.sqrt(n)
        total += np.abs(d) ** 2 / np.sum(w**2)
        count += 1
    assert ours.n_segments == count
    np.testing.assert_allclose(ours.psd[0], total / count, rtol=1e-10)
    # and the documented relation to the density scaling
    dens = welch_psd(x, 1_000.0, nperseg=n, detrend=False)
    np.testing.assert_allclose(dens.psd[0, 1:-1], ours.psd[0, 1:-1] * 2 * n / 1_000.0, rtol=1e-12)


def test_parseval_integrated_psd_equals_variance(noisy_channels):
    fs, x = noisy_channels
    ours = welch_psd(x, fs, nperseg=256)
    np.testing.assert_allclose(ours.total_power(), np.var(x, axis=1), rtol=0.02)
    # exact per-segment identity: sum(psd) df = mean over segments of sum(w^2 x^2)/sum(w^2)
    w = sig.get_window("hamming", 256)
    segs = np.lib.stride_tricks.sliding_window_view(x, 256, axis=-1)[:, ::128, :]
    segs = segs - segs.mean(axis=-1, keepdims=True)
    exact = np.mean(np.sum(w**2 * segs**2, axis=-1), axis=1) / np.sum(w**2)
    np.testing.assert_allclose(ours.total_power(), exact, rtol=1e-12)
    # band energy of the whole band is the total power; a sine's power is A^2/2
    np.testing.assert_allclose(band_energy(ours, (0, fs / 2)), ours.total_power(), rtol=1e-12)
    sine_band = band_energy(ours, (110, 136))[0]
    noise_density = 2 * 0.1**2 / fs
    assert sine_band - noise_density * 26 == pytest.approx(0.5**2 / 2, rel=0.03)


def test_peak_frequency_within_one_bin(noisy_channels):
    fs, x = noisy_channels
    ours = welch_psd(x, fs, window_seconds=0.1)
    peaks = ours.peak_frequency(f_min=5)
    assert abs(peaks[0] - 123.0) <= ours.resolution / 2 + 1e-9
    assert abs(peaks[1] - 400.0) <= ours.resolution / 2 + 1e-9


def test_spectrogram_matches_scipy(noisy_channels):
    fs, x = noisy_channels
    ours = spectrogram(x, fs, nperseg=200)
    f_ref, t_ref, s_ref = sig.spectrogram(x, fs, window="hamming", nperseg=200, noverlap=100,
                                          detrend="constant", scaling="density", mode="psd")
    np.testing.assert_allclose(ours.freqs, f_ref, rtol=1e-12)
    np.testing.assert_allclose(ours.times, t_ref, rtol=1e-12)
    np.testing.assert_allclose(ours.power, s_ref, rtol=1e-10)
    # the Welch PSD is the time average of the spectrogram
    np.testing.assert_allclose(ours.power.mean(axis=-1), welch_psd(x, fs, nperseg=200).psd, rtol=1e-12)


def test_suggest_band_brackets_the_excess_tone():
    rng = np.random.default_rng(11)
    fs = 380.0
    t = np.arange(int(20 * fs)) / fs
    rest = rng.normal(0, 0.01, (4, t.size))
    slip = rng.normal(0, 0.01, (4, t.size)) + 0.05 * np.sin(2 * np.pi * 20.0 * t) \
        + 0.03 * np.sin(2 * np.pi * 30.0 * t)
    p_slip = welch_psd(slip, fs, window_seconds=1.0)
    p_rest = welch_psd(rest, fs, window_seconds=1.0)
    band = suggest_band(p_slip, p_rest, fraction=0.9)
    assert 17.0 <= band.f_low <= 20.0
    assert 30.0 <= band.f_high <= 33.0
    assert band.captured >= 0.9
    # independent check: the excess energy inside the band from band_energy
    inside = np.mean(band_energy(p_slip, (band.f_low, band.f_high)) - band_energy(p_rest, (band.f_low, band.f_high)))
    total = np.sum(band.excess) * p_slip.resolution
    assert inside / total >= 0.9 - 0.01
    with pytest.raises(SpecificationError, match="no power above"):
        suggest_band(p_rest, p_rest)


def test_errors_and_exports(tmp_path, noisy_channels):
    fs, x = noisy_channels
    with pytest.raises(SpecificationError, match="longer than the signal"):
        welch_psd(x[:, :100], fs, nperseg=200)
    with pytest.raises(SpecificationError, match="not both"):
        welch_psd(x, fs, nperseg=100, window_seconds=0.1)
    bad = x.copy()
    bad[0, 5] = np.nan
    with pytest.raises(SpecificationError, match="NaN"):
        welch_psd(bad, fs)
    ours = welch_psd(x, fs, nperseg=128)
    path = tmp_path / "psd.csv"
    ours.to_csv(path)
    with open(path) as handle:
        assert handle.readline().strip() == "frequency_hz,ch1,ch2,ch3"
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_allclose(data[:, 1:].T, ours.psd, rtol=1e-15)
    import matplotlib

    matplotlib.use("Agg")
    assert ours.plot() is not None
    assert spectrogram(x, fs, nperseg=128).plot() is not None
