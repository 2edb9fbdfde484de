"""Tests of circuitlab.dsp.trials: ground truth, stimulus physics, reproducibility."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal as sig

from circuitlab.dsp.spectra import welch_psd
from circuitlab.dsp.trials import (
    fsr_protocol,
    generate_trial,
    generate_trials,
    mems_protocol,
    roughness_bandwidth,
)
from circuitlab.errors import SpecificationError


def test_mems_ground_truth_follows_the_thesis_protocol():
    trial = generate_trial("mems", seed=1)
    gt = trial.ground_truth
    assert trial.signals.shape == (16, int(6.5 * 380))
    assert trial.fs == 380.0
    # double ramp: 10 mm in 1.5 s then 10 mm in 1.0 s, 2.5 s of slip
    assert gt.slip_duration == pytest.approx(2.5, abs=1e-12)
    (t1, v1), (t2, v2) = gt.velocity_changes
    assert (t1, t2) == (gt.slip_start, gt.slip_start + 1.5)
    assert v1 == pytest.approx(10e-3 / 1.5) and v2 == pytest.approx(10e-3)
    # non-slip time: 2 s on each side (thesis Fig. 4.14)
    assert gt.slip_start == pytest.approx(2.0) and 6.5 - gt.slip_end == pytest.approx(2.0)
    assert gt.contact_start < gt.contact_end <= gt.slip_start < gt.slip_end <= gt.release_start
    # the position trace: still before slip start, 20 mm at the end, first movement
    # above 3 um within 3 um / v1 (+ one sample) of slip start
    x, t = trial.position, trial.time
    assert np.all(x[t <= gt.slip_start] == 0)
    assert x[-1] == pytest.approx(20e-3, rel=1e-12)
    first = t[np.argmax(x > 3e-6)]
    assert gt.slip_start <= first <= gt.slip_start + 3e-6 / v1 + 1 / trial.fs
    # slip mask agrees with the phase boundaries
    mask = trial.slip_mask
    assert mask.sum() == pytest.approx(2.5 * 380, abs=1)


@pytest.mark.parametrize("pitch_um", [400.0, 440.0, 480.0])
def test_slip_dominant_frequency_is_v_over_pitch(pitch_um):
    trial = generate_trial("mems", seed=int(pitch_um), pitch_um=pitch_um)
    gt = trial.ground_truth
    good = trial.channel_gains > 0.3
    (t1, v1), (t2, v2) = gt.velocity_changes
    for start, stop, velocity in ((t1 + 0.05, t2, v1), (t2 + 0.05, gt.slip_end, v2)):
        psd = welch_psd(trial.segment(start, stop)[good], trial.fs, window_seconds=0.5)
        mean_psd = psd.psd.mean(axis=0)
        mask = psd.freqs >= 5.0
        peak = psd.freqs[mask][np.argmax(mean_psd[mask])]
        expected = velocity / (pitch_um * 1e-6)  # eq. 2.6
        assert abs(peak - expected) <= psd.resolution, (peak, expected, psd.resolution)


def test_reproducible_from_seed_and_recorded():
    a = generate_trial("mems", seed=42, pitch_um=440)
    b = generate_trial("mems", seed=42, pitch_um=440)
    c = generate_trial("mems", seed=43, pitch_um=440)
    np.testing.assert_array_equal(a.signals, b.signals)
    assert a.ground_truth == b.ground_truth
    assert not np.allclose(a.signals, c.signals)
    trials = generate_trials("fsr", n_trials=3, seed=5, speed_cm_s=8)
    assert len({t.seed for t in trials}) == 3
    again = generate_trial("fsr", seed=trials[1].seed, speed_cm_s=8)
    np.testing.assert_array_equal(again.signals, trials[1].signals)
    with pytest.raises(SpecificationError, match="integer"):
        generate_trial("mems", seed=1.5)  # type: ignore[arg-type]


def test_taps_and_bumps_lie_outside_slip():
    for seed in range(25):
        for name in ("mems", "fsr"):
            trial = generate_trial(name, seed=seed)
            gt = trial.ground_truth
            kinds = [e.kind for e in gt.events]
            assert kinds.count("tap") == trial.protocol.n_taps
            assert kinds.count("bump") == trial.protocol.n_bumps
            for event in gt.events:
                end = event.time + event.duration
                assert end <= gt.slip_start or event.time >= gt.slip_end, (name, seed, event)
                if event.kind in ("tap", "bump"):
                    # inside a hold phase, while the finger is in contact
                    assert gt.contact_end <= event.time and end <= gt.release_start


def test_transients_are_visible_outside_slip():
    """A tap really is in the signal: the tap window has more power than a quiet window."""
    trial = generate_trial("mems", seed=9, n_bumps=0, n_taps=1, contact_ringing=0.0)
    tap = next(e for e in trial.ground_truth.events if e.kind == "tap")
    good = trial.channel_gains > 0.3
    around = trial.segment(tap.time, tap.time + 0.03)[good]
    quiet_start = tap.time + 0.3 if tap.time + 0.4 < trial.ground_truth.slip_start else trial.ground_truth.contact_end + 0.05
    quiet = trial.segment(quiet_start, quiet_start + 0.03)[good]
    assert np.std(around, axis=1).mean() > 3 * np.std(quiet, axis=1).mean()


def test_roughness_bandwidth_anchors_and_rms_scaling():
    assert roughness_bandwidth(0.2e-6) == pytest.approx(100.0, rel=1e-12)
    assert roughness_bandwidth(3.2e-6) == pytest.approx(700.0, rel=1e-12)
    quiet = dict(noise_rms=0.0, n_taps=0, n_bumps=0, contact_ringing=0.0, contact_level=0.0)
    for speed, rough in ((2.0, 0.8), (8.0, 3.2)):
        trial = generate_trial("fsr", seed=3, speed_cm_s=speed, roughness_um=rough, **quiet)
        gt = trial.ground_truth
        slip = trial.segment(gt.slip_start + 0.02, gt.slip_end)[0]
        expected = 0.010 * math.sqrt(speed / 4) * math.sqrt(rough / 0.8) * trial.channel_gains[0]
        assert np.sqrt(np.mean(slip**2)) == pytest.approx(expected, rel=0.15)
        assert np.all(trial.segment(0, gt.slip_start)[0] == 0)


def test_rough_surface_spectrum_follows_the_roughness_corner():
    quiet = dict(noise_rms=0.0, n_taps=0, n_bumps=0, contact_ringing=0.0, contact_level=0.0)
    fractions = []
    fs = 50_000.0  # rendered well above the band, so nothing aliases
    for rough in (0.2, 0.8, 3.2):
        trial = generate_trial("fsr", seed=4, speed_cm_s=2.0, roughness_um=rough, fs=fs, **quiet)
        gt = trial.ground_truth
        psd = welch_psd(trial.segment(gt.slip_start + 0.02, gt.slip_end), trial.fs, nperseg=6400)
        fc = roughness_bandwidth(rough * 1e-6)
        below = np.sum(psd.psd[0, psd.freqs <= fc]) / np.sum(psd.psd[0])
        # oracle: the same fraction for the analog shaping filter's own |H|^2
        # (1st-order high-pass at 20 Hz, 2nd-order Butterworth low-pass at fc, up to 20 fc)
        f = psd.freqs[psd.freqs <= 20 * fc]
        _, h = sig.freqs_zpk([0.0], [-2 * np.pi * 20.0], 1.0, worN=2 * np.pi * f)
        _, lp = sig.freqs(*sig.butter(2, 2 * np.pi * fc, analog=True), worN=2 * np.pi * f)
        power = np.abs(h * lp) ** 2
        expected = np.sum(power[f <= fc]) / np.sum(power)
        assert below == pytest.approx(expected, abs=0.06), (rough, below, expected)
        fractions.append(np.sum(psd.psd[0, psd.freqs <= 100.0]) / np.sum(psd.psd[0]))
    # rougher surface: less of the slip power below 100 Hz
    assert fractions[0] > fractions[1] > fractions[2]


def test_csv_round_trip_with_recording_reader(tmp_path):
    recordings = pytest.importorskip("circuitlab.io.recordings")
    trial = generate_trial("mems", seed=2)
    path = tmp_path / "trial.csv"
    assert trial.to_csv(path) == path.read_text()
    with open(path) as handle:
        assert handle.readline().strip() == "time_s," + ",".join(f"ch{i}" for i in range(1, 17))
    rec = recordings.read_recording(path, expected_fs=380.0)
    np.testing.assert_allclose(rec.data, trial.signals, rtol=1e-15, atol=0)
    assert rec.fs == pytest.approx(380.0, rel=1e-9)


def test_subsample_and_high_rate_rendering():
    fast = generate_trial("fsr", seed=8, fs=50_000.0)
    slow = fast.subsample(25)
    assert slow.fs == 2_000.0
    np.testing.assert_allclose(np.diff(slow.time), 1 / 2_000.0, rtol=1e-9)
    np.testing.assert_array_equal(slow.signals, fast.signals[:, ::25])
    assert slow.ground_truth == fast.ground_truth


def test_invalid_specifications_raise():
    with pytest.raises(SpecificationError, match="unknown protocol option"):
        mems_protocol(pitch=400)
    with pytest.raises(SpecificationError, match="unknown protocol"):
        generate_trial("accelerometer", seed=1)
    with pytest.raises(SpecificationError, match="out of order"):
        fsr_protocol(slip_start=0.1)
    with pytest.raises(SpecificationError, match="bandwidth"):
        generate_trial("fsr", seed=1, roughness_um=3.2, fs=1_000.0)
    with pytest.raises(SpecificationError, match="no room"):
        generate_trial("fsr", seed=1, n_taps=40)
