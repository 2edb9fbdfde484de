"""What the slip comparison runs: trial sets, threshold-rule defaults and detectors.

The published figures (:data:`THESIS_FIGURES`), the trial sets of each protocol
(:func:`trial_sets`), the fixed parameters of the threshold rule and the
detectors of the comparison (:class:`DetectorSpec`, :func:`default_detectors`).
"""

from __future__ import annotations

from typing import Any

from circuitlab.data_classes import dataclass
from circuitlab.dsp.blocks import SlipStage
from circuitlab.dsp.discretize import METHODS
from circuitlab.errors import SpecificationError

__all__ = [
    "THESIS_FIGURES",
    "DetectorSpec",
    "band_stop_variant",
    "default_detectors",
    "trial_sets",
]

#: Published figures (thesis §4.4.1, §4.4.2), for side-by-side display only.
THESIS_FIGURES: dict[str, dict[str, Any]] = {
    "fsr": {
        "what": "thesis §4.4.2: hardware slip stage (analog filter + diode + RC, "
                "envelope sampled at 2 kHz, 40 ms software threshold) on FSR trials",
        "detector": "analog",
        "sets": {"0.2 um": {"mean_delay_ms": 35.44, "false_positive_percent": 0.0},
                 "0.8 um": {"mean_delay_ms": 31.89, "false_positive_percent": 0.0},
                 "3.2 um": {"mean_delay_ms": 25.71, "false_positive_percent": 0.0}},
        "note": "no false positives reported",
    },
    "mems": {
        "what": "thesis §4.4.1 (Table 4.2): digital pipeline on the 16-channel MEMS sensor",
        "detector": "digital",
        "sets": {"400 um": {"mean_delay_ms": 36.02, "false_positive_percent": 1.01},
                 "440 um": {"mean_delay_ms": 41.78, "false_positive_percent": 0.11},
                 "480 um": {"mean_delay_ms": 48.90, "false_positive_percent": 0.88}},
        "note": "30/30 slips detected",
    },
}

FSR_SPEEDS_CM_S = (2.0, 4.0, 8.0)
FSR_ROUGHNESS_UM = (0.2, 0.8, 3.2)
MEMS_PITCHES_UM = (400.0, 440.0, 480.0)
DEFAULT_MARGIN = 1.5
DEFAULT_POST_SLIP_EXCLUSION = 0.15
MAX_DELAY_S = 0.070
#: Default internal (analog simulation) rate per protocol, rounded to a multiple of the DAQ rate.
#: MEMS trials have 16 channels of 6.5 s: 38 kHz keeps the run short and the Tustin
#: equivalent within 0.1 dB of the stage over 1 Hz-7.6 kHz (its content is < 200 Hz plus noise).
DEFAULT_INTERNAL_RATE = {"fsr": 100e3, "mems": 38e3}


def trial_sets(protocol: str) -> tuple[tuple[str, dict[str, Any]], ...]:
    """The trial sets of a protocol: ``(label, keyword arguments of generate_trials)`` pairs.

    Parameters
    ----------
    protocol
        ``"fsr"`` (one set per surface roughness) or ``"mems"`` (one per grating pitch).

    Examples
    --------
    >>> [label for label, _ in trial_sets("fsr")]
    ['0.2 um', '0.8 um', '3.2 um']
    """
    if protocol == "fsr":
        return tuple((f"{r:g} um", {"roughness_um": r}) for r in FSR_ROUGHNESS_UM)
    if protocol == "mems":
        return tuple((f"{p:g} um", {"pitch_um": p}) for p in MEMS_PITCHES_UM)
    raise SpecificationError(f"unknown protocol {protocol!r}: use 'fsr' or 'mems'")


def _trial_condition(protocol: str, index: int) -> tuple[str, dict[str, Any]]:
    if protocol == "fsr":
        speed = FSR_SPEEDS_CM_S[index % len(FSR_SPEEDS_CM_S)]
        return f"{speed:g} cm/s", {"speed_cm_s": speed}
    return "double ramp 6.7/10 mm/s", {}


@dataclass(frozen=True)
class DetectorSpec:
    """One detector of the comparison.

    Attributes
    ----------
    label
        Short name (``"digital"``, ``"analog"``, ``"c2d-tustin"``...).
    family
        ``"a"`` (digital), ``"b"`` (analog at the internal rate) or ``"c"``
        (discrete equivalent at the DAQ rate).
    description
        One line for the summary.
    method, prewarp
        Discretization (family c).
    rectifier
        ``"diode"`` or ``"precision"`` (families b, c).
    calibrated
        Threshold from the calibration rule (else the preset's).
    drop_band_stops
        Family a only: indices of the preset's band-stops to leave out (a
        variant, not the thesis preset: ``(0,)`` removes the FSR preset's
        1-9 Hz band-stop, whose slowest pole rings for ~0.7 s after contact;
        see :func:`band_stop_variant`).
    """

    label: str
    family: str
    description: str
    method: str | None = None
    prewarp: float | None = None
    rectifier: str = "diode"
    calibrated: bool = True
    drop_band_stops: tuple[int, ...] = ()


def band_stop_variant() -> DetectorSpec:
    """The digital preset without its first (low) band-stop, preset threshold (not a default detector)."""
    return DetectorSpec("digital-no-lowstop", "a",
                        "digital pipeline without the preset's first (low) band-stop, preset threshold "
                        "(variant, not the thesis preset)", calibrated=False, drop_band_stops=(0,))


def default_detectors(stage: SlipStage, fs_daq: float) -> tuple[DetectorSpec, ...]:
    """The detectors of the comparison for ``stage`` at the DAQ rate ``fs_daq``.

    The digital pipeline (preset and calibrated threshold), the analog stage (diode and precision
    rectifier) and one discrete equivalent per method of :data:`circuitlab.dsp.discretize.METHODS`,
    plus Tustin pre-warped at the stage's first -3 dB corner (0.45·fs_daq above Nyquist).

    Parameters
    ----------
    stage
        The analog slip stage (:func:`circuitlab.dsp.blocks.slip_stage`).
    fs_daq
        Sampling rate of the acquisition, Hz.
    """
    corners = stage.block.minus_3db_frequencies()
    prewarp = corners[0] if corners and corners[0] < 0.5 * fs_daq else 0.45 * fs_daq
    specs = [
        DetectorSpec("digital", "a", "digital pipeline, preset threshold", calibrated=False),
        DetectorSpec("digital-cal", "a", "digital pipeline, threshold by the calibration rule"),
        DetectorSpec("analog", "b", "analog slip stage (1N4148) at the internal rate, envelope sampled"),
        DetectorSpec("analog-precision", "b", "analog slip stage with a precision rectifier",
                     rectifier="precision"),
    ]
    for method in METHODS:
        specs.append(DetectorSpec(f"c2d-{method}", "c", f"{method} equivalent at the DAQ rate + diode/RC",
                                  method=method))
        if method == "tustin":
            specs.append(DetectorSpec(
                "c2d-tustin-pw", "c", f"tustin pre-warped at {prewarp:.4g} Hz at the DAQ rate + diode/RC",
                method="tustin", prewarp=round(prewarp, 3)))
    return tuple(specs)
