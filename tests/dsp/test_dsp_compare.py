"""The analog-vs-discrete-vs-digital slip comparison (circuitlab.dsp.compare).

Oracles: an independent re-implementation of the documented threshold rule and of one
detector chain (scipy.signal.bilinear_zpk + sosfilt on the MNA ZPK of the reference
netlist, numpy convolution for the 40 ms window mean, direct counting for delay and false
positives), the builtin AC analysis (stacked MNA solve, checked against ngspice elsewhere)
for the error reports, and the file formats themselves.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import bilinear_zpk, freqz_zpk, sosfilt, zpk2sos

from circuitlab.analysis.ac import ac_analysis
from circuitlab.analysis.linear import transfer_function_zpk
from circuitlab.dsp.compare import (
    THESIS_FIGURES,
    DetectorSpec,
    compare_slip_detection,
    trial_sets,
)
from circuitlab.dsp.envelope import EnvelopeDetector
from circuitlab.dsp.trials import generate_trial
from circuitlab.errors import SpecificationError
from circuitlab.netlist.circuit import Circuit

from support import DATA

ROOT = Path(__file__).resolve().parents[2]
SEED = 3
FS_DAQ, FS_INT, FACTOR = 2000.0, 100e3, 50
SPEEDS = (2.0, 4.0, 8.0)


@pytest.fixture(scope="module")
def comparison():  # noqa: ANN201
    return compare_slip_detection(protocol="fsr", n_trials=2, seed=SEED, calibration_trials=1)


@pytest.fixture(scope="module")
def analog_zpk():  # noqa: ANN201
    # the linear part of the default stage (TL074 linearized = single pole, A0 2e5, GBW 3 MHz)
    return transfer_function_zpk(Circuit.from_spice(DATA / "slip_stage.cir").flatten(), "out")


def _chain(signals: np.ndarray, fs: float, zpk, detector: EnvelopeDetector) -> np.ndarray:  # noqa: ANN001
    z, p, k = bilinear_zpk(*zpk, fs)
    y = np.clip(sosfilt(zpk2sos(z, p, np.real(k)), signals, axis=-1), -13.5, 13.5)
    return detector.simulate(y, fs).output


def _window_mean(envelope: np.ndarray, window: int = 80) -> np.ndarray:
    kernel = np.ones(window) / window
    return np.array([np.convolve(row, kernel)[: row.size] for row in envelope])


def _trial(kind: str, set_index: int, index: int):  # noqa: ANN202
    stream = np.random.SeedSequence(SEED).spawn(2)[0 if kind == "scoring" else 1]
    seed = int(stream.spawn(3)[set_index].generate_state(index + 1)[index])
    _, kwargs = trial_sets("fsr")[set_index]
    return generate_trial("fsr", seed=seed, fs=FS_INT, speed_cm_s=SPEEDS[index % 3], **kwargs), seed


def test_table_is_consistent_with_the_outcomes(comparison) -> None:  # noqa: ANN001
    labels = [d.label for d in comparison.detectors]
    assert {"digital", "digital-cal", "analog", "analog-precision", "c2d-tustin", "c2d-tustin-pw", "c2d-zoh",
            "c2d-foh", "c2d-matched", "c2d-impulse"} == set(labels)
    assert len(comparison.summaries) == len(labels) * 3
    for s in comparison.summaries:
        mine = [o for o in comparison.outcomes if o.detector == s.detector and o.trial_set == s.trial_set]
        assert s.n_trials == len(mine) == 2
        delays = [o.delay_s * 1e3 for o in mine if o.detected]
        assert s.n_detected == len(delays)
        assert s.true_positive_rate == pytest.approx(len(delays) / 2)
        if delays:
            assert s.mean_delay_ms == pytest.approx(np.mean(delays), rel=1e-12)
        else:
            assert math.isnan(s.mean_delay_ms)
        assert s.false_positive_percent == pytest.approx(np.mean([o.false_positive_percent for o in mine]))
    assert comparison.thresholds["digital"] == 0.5  # the preset's, not calibrated
    # the speeds cycle 2, 4, 8 cm/s within a set
    conditions = [o.condition for o in comparison.outcomes if o.detector == "analog" and o.trial_set == "0.2 um"]
    assert conditions == ["2 cm/s", "4 cm/s"]


def test_threshold_rule_reproduced_independently(comparison, analog_zpk) -> None:  # noqa: ANN001
    envelope = EnvelopeDetector()  # 1N4148 into 100 kOhm || 100 nF, as the default stage
    largest = {"analog": 0.0, "c2d-tustin": 0.0}
    for k in range(3):
        trial, _ = _trial("calibration", k, 0)
        gt = trial.ground_truth
        daq = trial.subsample(FACTOR)
        analog = _chain(trial.signals, FS_INT, analog_zpk, envelope)[:, ::FACTOR]
        c2d = _chain(daq.signals, FS_DAQ, analog_zpk, envelope)
        outside = (daq.time < gt.slip_start) | (daq.time >= gt.slip_end + 0.15)
        largest["analog"] = max(largest["analog"], _window_mean(analog)[0, outside].max())
        largest["c2d-tustin"] = max(largest["c2d-tustin"], _window_mean(c2d)[0, outside].max())
    for label, value in largest.items():
        assert comparison.thresholds[label] == pytest.approx(1.5 * value, rel=1e-6), label
    assert comparison.margin == 1.5 and comparison.post_slip_exclusion == 0.15


def test_one_detector_scored_independently(comparison, analog_zpk) -> None:  # noqa: ANN001
    threshold = comparison.thresholds["analog"]
    for set_index, (label, _) in enumerate(trial_sets("fsr")):
        trial, seed = _trial("scoring", set_index, 1)
        gt = trial.ground_truth
        daq = trial.subsample(FACTOR)
        envelope = _chain(trial.signals, FS_INT, analog_zpk, EnvelopeDetector())[:, ::FACTOR]
        on = _window_mean(envelope)[0] > threshold
        t = daq.time
        inside = (t >= gt.slip_start) & (t < gt.slip_end)
        rising = np.flatnonzero(on & ~np.concatenate([[False], on[:-1]]) & inside)
        outcome = [o for o in comparison.outcomes if o.detector == "analog" and o.trial_set == label][1]
        assert outcome.seed == seed
        if rising.size:
            assert outcome.detected
            assert outcome.delay_s == pytest.approx(t[rising[0]] - gt.slip_start, abs=1e-12)
        else:
            assert not outcome.detected and math.isnan(outcome.delay_s)
        fp = 100 * np.count_nonzero(on & ~inside) / np.count_nonzero(~inside)
        assert outcome.false_positive_percent == pytest.approx(fp, abs=1e-9)


def test_error_reports_against_mna(comparison, analog_zpk) -> None:  # noqa: ANN001
    circuit = Circuit.from_spice(DATA / "slip_stage.cir")
    daq = comparison.daq_reports["c2d-tustin"]
    analog = ac_analysis(circuit, node="out", frequencies=daq.freqs).response
    z, p, k = bilinear_zpk(*analog_zpk, FS_DAQ)
    _, discrete = freqz_zpk(z, p, k, worN=daq.freqs, fs=FS_DAQ)
    expected = np.max(np.abs(20 * np.log10(np.abs(discrete / analog))))
    assert daq.max_magnitude_error_db == pytest.approx(expected, abs=1e-6)
    assert expected > 1.0  # not faithful at 2 kHz
    signal = comparison.internal_reports["signal band"]
    assert signal.band == (1.0, 10e3) and signal.fs == FS_INT
    analog = ac_analysis(circuit, node="out", frequencies=signal.freqs).response
    z, p, k = bilinear_zpk(*analog_zpk, FS_INT)
    _, discrete = freqz_zpk(z, p, k, worN=signal.freqs, fs=FS_INT)
    expected = np.max(np.abs(20 * np.log10(np.abs(discrete / analog))))
    assert signal.max_magnitude_error_db == pytest.approx(expected, abs=1e-6)
    assert expected < 0.1  # faithful at the internal rate, unlike at the 2 kHz DAQ rate
    text = " ".join(comparison.notes)
    assert "Nyquist" in text and "1.061 kHz" in text and "670 Hz" in text
    assert "circuitlab.analysis.tran) was not used" in text


def test_write_folder(comparison, tmp_path: Path) -> None:  # noqa: ANN001
    written = comparison.write(tmp_path / "out")
    names = {p.name for p in written}
    assert {"summary.csv", "trials.csv", "error_reports.csv", "delays.png", "false_positives.png",
            "responses.png", "example_trial.png", "summary.md"} <= names
    for name in ("delays.png", "false_positives.png", "responses.png", "example_trial.png"):
        assert (tmp_path / "out" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    header = (tmp_path / "out" / "summary.csv").read_text().splitlines()[0].split(",")
    assert header[:8] == ["detector", "trial_set", "n_trials", "n_detected", "n_within_70ms", "mean_delay_ms",
                          "std_delay_ms", "true_positive_rate"]
    rows = (tmp_path / "out" / "trials.csv").read_text().splitlines()
    assert len(rows) == 1 + len(comparison.outcomes)
    summary = (tmp_path / "out" / "summary.md").read_text()
    for value in THESIS_FIGURES["fsr"]["sets"].values():
        assert f"{value['mean_delay_ms']:.2f}" in summary
    assert "Thesis figures" in summary and "calibration" in summary
    assert not [p for p in (tmp_path / "out").iterdir() if p.name.endswith(".tmp")]


def test_reproducible_and_seeded() -> None:
    detectors = (DetectorSpec("analog", "b", "analog"), DetectorSpec("c2d-tustin", "c", "tustin", method="tustin"))
    runs = [compare_slip_detection(n_trials=1, seed=11, calibration_trials=1, detectors=detectors)
            for _ in range(2)]
    assert runs[0].outcomes == runs[1].outcomes
    assert runs[0].thresholds == runs[1].thresholds
    # the documented seed stream: SeedSequence(seed).spawn(2)[0] -> one child per set
    children = np.random.SeedSequence(11).spawn(2)[0].spawn(3)
    expected = [int(child.generate_state(1)[0]) for child in children]
    assert [o.seed for o in runs[0].outcomes if o.detector == "analog"] == expected


def test_mems_protocol_smoke() -> None:
    detectors = (DetectorSpec("digital", "a", "preset", calibrated=False), DetectorSpec("analog", "b", "analog"))
    result = compare_slip_detection(protocol="mems", n_trials=1, calibration_trials=1, internal_rate=380 * 20,
                                    detectors=detectors)
    assert result.fs_daq == 380.0 and result.internal_rate == 7600.0
    assert [s.trial_set for s in result.summaries] == ["400 um", "440 um", "480 um"] * 2
    assert any("MEMS protocol" in note for note in result.notes)
    # the grating fundamental (14-25 Hz) is two decades below the stage's corners
    assert all(row["stage_gain_on_vibration_dB"] < 0 for row in result.seen)


def test_errors() -> None:
    with pytest.raises(SpecificationError, match="unknown protocol"):
        compare_slip_detection(protocol="glass")
    with pytest.raises(SpecificationError, match="integer multiple"):
        compare_slip_detection(n_trials=1, internal_rate=12345.0)
    with pytest.raises(SpecificationError, match="positive integer"):
        compare_slip_detection(n_trials=0)


def test_cli_writes_the_folder(tmp_path: Path) -> None:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = tmp_path / "cmp"
    result = subprocess.run(
        [sys.executable, "-m", "circuitlab", "slip-compare", "--trials", "1", "--calibration-trials", "1",
         "--seed", "5", "-o", str(out)], env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "| detector | set |" in result.stdout and "thesis mean delay" in result.stdout
    assert "circuitlab slip-compare: 6/6 trials" in result.stderr
    assert (out / "summary.md").exists() and (out / "delays.png").exists()
    blocker = tmp_path / "file"
    blocker.write_text("x")
    bad = subprocess.run([sys.executable, "-m", "circuitlab", "slip-compare", "-o", str(blocker)], env=env,
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "not a folder" in bad.stderr


def test_intervals_and_on_at_slip_start(comparison) -> None:  # noqa: ANN001
    from circuitlab.dsp.compare.result import wilson_interval

    for s in comparison.summaries:
        mine = [o for o in comparison.outcomes if o.detector == s.detector and o.trial_set == s.trial_set]
        assert s.n_on_at_slip_start == sum(o.on_at_slip_start for o in mine)
        # Wilson score interval, recomputed by hand (z = 1.96)
        n, p, z = len(mine), s.n_detected / len(mine), 1.959963984540054
        centre = (p + z * z / (2 * n)) / (1 + z * z / n)
        half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
        assert (s.tpr_ci_low, s.tpr_ci_high) == pytest.approx((max(0, centre - half), min(1, centre + half)))
        if s.n_detected >= 2:
            delays = [o.delay_s * 1e3 for o in mine if o.detected]
            assert min(delays) <= s.mean_delay_ci_low_ms <= s.mean_delay_ms <= s.mean_delay_ci_high_ms <= max(delays)
        else:
            assert math.isnan(s.mean_delay_ci_low_ms)
    assert wilson_interval(0, 20) == pytest.approx((0.0, 0.16113), abs=1e-4)
    assert "ON at slip start" in comparison.table_markdown() and "[95 % CI]" in comparison.table_markdown()


def test_band_stop_variant_removes_the_low_band_stop() -> None:
    from circuitlab.dsp.compare import band_stop_variant

    detectors = (DetectorSpec("digital", "a", "preset", calibrated=False), band_stop_variant())
    result = compare_slip_detection(n_trials=1, calibration_trials=1, seed=2, detectors=detectors)
    assert result.thresholds["digital-no-lowstop"] == 0.5
    # the variant's envelope settles sooner after contact: fewer false positives on every trial
    for a, b in zip(*[[o for o in result.outcomes if o.detector == label] for label in ("digital", "digital-no-lowstop")]):
        assert b.false_positive_percent < a.false_positive_percent
    with pytest.raises(SpecificationError, match="out of range"):
        compare_slip_detection(n_trials=1, detectors=(DetectorSpec("x", "a", "x", drop_band_stops=(7,)),))
