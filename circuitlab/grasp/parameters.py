"""Parameters of the slip-prevention experiment (thesis §4.4.4), each a frozen dataclass.

What the thesis gives is used as printed: the objects and their masses (egg
60 g, cup 50 g, highlighter 10 g), the grasps (tripod for the cup, bipod for
the highlighter, both for the egg), the push (1 cm at 2 or 4 cm/s, two pushes
without slip control, one with it), the hardware slip chain's delays
(35.44 / 31.89 / 25.71 ms, §4.4.2) and its 40 ms decision window.  Everything
else — friction, grip references, the finger actuator, the probe's compliance,
the reaction law, the failure criterion — is not in the thesis (it refers to
Barone 2016); the defaults below are argued in docs/grasp.md, one paragraph
each, and every one can be overridden.
"""

from __future__ import annotations

import math
from dataclasses import fields, replace
from typing import Any

from circuitlab.data_classes import dataclass
from circuitlab.errors import SpecificationError

__all__ = [
    "GraspObject",
    "OBJECTS",
    "FrictionModel",
    "GripModel",
    "ActuatorModel",
    "ProbeModel",
    "DetectorModel",
    "DETECTOR_PRESETS",
    "ReactionModel",
    "ContactModel",
    "GraspSetup",
    "detector_preset",
]


def _positive(owner: str, name: str, value: float, *, allow_zero: bool = False) -> None:
    ok = math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise SpecificationError(f"{owner}: {name} must be finite and {bound}, got {value!r}")


@dataclass(frozen=True)
class GraspObject:
    """An object of Table 4.3 and the grasp that holds it.

    Attributes
    ----------
    name
        Key in :data:`OBJECTS` (``"cup"``, ``"highlighter"``, ``"egg-tripod"``, ``"egg-bipod"``).
    mass_kg
        Mass (thesis §4.4.4: egg 60 g, cup 50 g, highlighter 10 g).
    grasp
        ``"tripod"`` (thumb against index and middle, eq. 2.17) or ``"bipod"``
        (thumb against index).
    """

    name: str
    mass_kg: float
    grasp: str

    def __post_init__(self) -> None:
        _positive(f"object {self.name}", "mass_kg", self.mass_kg)
        if self.grasp not in ("tripod", "bipod"):
            raise SpecificationError(f"object {self.name}: grasp must be 'tripod' or 'bipod', got {self.grasp!r}")


#: The four rows of Table 4.3.
OBJECTS: dict[str, GraspObject] = {
    "cup": GraspObject("cup", 0.050, "tripod"),
    "highlighter": GraspObject("highlighter", 0.010, "bipod"),
    "egg-tripod": GraspObject("egg-tripod", 0.060, "tripod"),
    "egg-bipod": GraspObject("egg-bipod", 0.060, "bipod"),
}


@dataclass(frozen=True)
class FrictionModel:
    """Coulomb friction of a silicone fingertip cap on the object, drawn per trial.

    Attributes
    ----------
    static_median
        Median static coefficient μs (lognormal across trials).
    static_log_sigma
        Standard deviation of ln μs across trials (0 = every trial at the median).
    kinetic_ratio
        μk / μs (0 < ratio <= 1).
    """

    static_median: float = 0.6
    static_log_sigma: float = 0.3
    kinetic_ratio: float = 0.8

    def __post_init__(self) -> None:
        _positive("friction", "static_median", self.static_median)
        _positive("friction", "static_log_sigma", self.static_log_sigma, allow_zero=True)
        _positive("friction", "kinetic_ratio", self.kinetic_ratio)
        if self.kinetic_ratio > 1:
            raise SpecificationError(f"friction: kinetic_ratio must be <= 1 (μk <= μs), got {self.kinetic_ratio}")


@dataclass(frozen=True)
class GripModel:
    """Steady-state force references of the force/position control.

    Attributes
    ----------
    reference_n
        Force reference of index and middle fingers, N; the thumb's force follows
        from the grasp's normal equilibrium (:mod:`circuitlab.grasp.contact`).
    force_error_sigma
        Relative standard deviation of the true force about the reference, per
        trial and finger (FSR calibration error: the loop regulates the reading).
    """

    reference_n: float = 2.0
    force_error_sigma: float = 0.10

    def __post_init__(self) -> None:
        _positive("grip", "reference_n", self.reference_n)
        _positive("grip", "force_error_sigma", self.force_error_sigma, allow_zero=True)


@dataclass(frozen=True)
class ActuatorModel:
    """Closed-loop force response of one IH2 finger, with saturation.

    Attributes
    ----------
    order
        1: ``1/(τs + 1)``; 2: ``ωn²/(s² + 2ζωn s + ωn²)``.
    time_constant_s
        τ of the first-order loop; for ``order=2``, ``ωn = 1/τ`` unless
        ``natural_frequency`` is given.
    damping_ratio
        ζ of the second-order loop.
    natural_frequency
        ωn in rad/s for ``order=2`` (default ``1/time_constant_s``).
    max_force_n
        The commanded force is clipped to ``[0, max_force_n]``.
    """

    order: int = 1
    time_constant_s: float = 0.1
    damping_ratio: float = 0.7
    natural_frequency: float | None = None
    max_force_n: float = 8.0

    def __post_init__(self) -> None:
        if self.order not in (1, 2):
            raise SpecificationError(f"actuator: order must be 1 or 2, got {self.order!r}")
        _positive("actuator", "time_constant_s", self.time_constant_s)
        _positive("actuator", "damping_ratio", self.damping_ratio)
        if self.natural_frequency is not None:
            _positive("actuator", "natural_frequency", self.natural_frequency)
        _positive("actuator", "max_force_n", self.max_force_n)

    @property
    def omega_n(self) -> float:
        """Natural frequency of the second-order loop, rad/s."""
        return self.natural_frequency if self.natural_frequency is not None else 1.0 / self.time_constant_s


@dataclass(frozen=True)
class ProbeModel:
    """The robot probe: a spring-damper whose set point moves ``distance_m`` at ``speed_m_s``.

    Attributes
    ----------
    stiffness_n_per_m
        Stiffness between the set point and the object (robot impedance and probe in series).
    damping_ratio
        Damping of the contact, as a ratio of ``2·sqrt(k·m)`` with the object's mass.
    distance_m, speed_m_s
        The push (thesis: 1 cm at 2 or 4 cm/s).
    pushes
        Number of identical pushes (thesis: 2 without slip control, 1 with it).
    dwell_s
        Time the set point holds at the end of a push before it is withdrawn.
    direction
        ``"down"`` (along gravity, the default) or ``"up"``.
    """

    stiffness_n_per_m: float = 500.0
    damping_ratio: float = 0.7
    distance_m: float = 0.01
    speed_m_s: float = 0.04
    pushes: int = 1
    dwell_s: float = 0.5
    direction: str = "down"

    def __post_init__(self) -> None:
        _positive("probe", "stiffness_n_per_m", self.stiffness_n_per_m)
        _positive("probe", "damping_ratio", self.damping_ratio, allow_zero=True)
        _positive("probe", "distance_m", self.distance_m)
        _positive("probe", "speed_m_s", self.speed_m_s)
        _positive("probe", "dwell_s", self.dwell_s, allow_zero=True)
        if not isinstance(self.pushes, int) or self.pushes < 1:
            raise SpecificationError(f"probe: pushes must be a whole number >= 1, got {self.pushes!r}")
        if self.direction not in ("down", "up"):
            raise SpecificationError(f"probe: direction must be 'down' or 'up', got {self.direction!r}")

    @property
    def push_duration_s(self) -> float:
        """Duration of the moving part of one push."""
        return self.distance_m / self.speed_m_s


@dataclass(frozen=True)
class DetectorModel:
    """The slip detector as seen by the controller: delay, misses, false positives.

    Attributes
    ----------
    name
        Label (a key of :data:`DETECTOR_PRESETS` or ``"custom"``).
    delay_s
        Mean delay from slip start to ON.
    delay_spread_s
        Half-width of the uniform spread of the delay across trials.
    miss_probability
        Probability that a slip event gives no ON at all.
    false_positive_percent
        ON time outside slip as a percentage of that time (the thesis' definition);
        modelled as ON bursts of ``hold_s`` at random instants.
    hold_s
        How long ON stays after the slip stops (the 40 ms decision window).
    slip_start_m
        Relative movement that counts as slip start (thesis: 3-5 µm, §4.4.1).
    """

    name: str = "thesis-fsr"
    delay_s: float = 0.03101
    delay_spread_s: float = 0.00487
    miss_probability: float = 0.0
    false_positive_percent: float = 0.0
    hold_s: float = 0.040
    slip_start_m: float = 4e-6

    def __post_init__(self) -> None:
        _positive("detector", "delay_s", self.delay_s, allow_zero=True)
        _positive("detector", "delay_spread_s", self.delay_spread_s, allow_zero=True)
        if self.delay_spread_s > self.delay_s:
            raise SpecificationError("detector: delay_spread_s must not exceed delay_s (no negative delays)")
        if not (0.0 <= self.miss_probability <= 1.0):
            raise SpecificationError(f"detector: miss_probability must be in [0, 1], got {self.miss_probability!r}")
        if not (0.0 <= self.false_positive_percent < 100.0):
            raise SpecificationError(
                f"detector: false_positive_percent must be in [0, 100), got {self.false_positive_percent!r}")
        _positive("detector", "hold_s", self.hold_s)
        _positive("detector", "slip_start_m", self.slip_start_m)


#: Detector presets: the thesis' hardware FSR chain and the toolkit's own chains as
#: measured by ``circuitlab slip-compare`` (docs/slip.md, seed 0, 20 trials per set).
DETECTOR_PRESETS: dict[str, DetectorModel] = {
    # §4.4.2: 35.44 / 31.89 / 25.71 ms on 0.2 / 0.8 / 3.2 µm, no false positives, all detected;
    # mean of the three 31.01 ms, spread to the extreme set means (±4.87 ms)
    "thesis-fsr": DetectorModel("thesis-fsr", 0.03101, 0.00487, 0.0, 0.0),
    # toolkit analog slip stage (1N4148), 3.2 µm: 6.3 ms, 20/20, FP 2.84 %
    "toolkit-analog-3.2um": DetectorModel("toolkit-analog-3.2um", 0.0063, 0.0012, 0.0, 2.84),
    # toolkit analog slip stage, 0.8 µm: 146 ms, 12/20 detected, FP 0.23 %
    "toolkit-analog-0.8um": DetectorModel("toolkit-analog-0.8um", 0.146, 0.081, 0.4, 0.23),
    # toolkit digital FSR preset, 0.8 µm: 39.3 ms, 19/20, FP 54.4 %
    "toolkit-digital-0.8um": DetectorModel("toolkit-digital-0.8um", 0.0393, 0.0071, 0.05, 54.4),
}


def detector_preset(name: str, **overrides: Any) -> DetectorModel:
    """A detector preset, with fields replaced by ``overrides``.

    Parameters
    ----------
    name
        A key of :data:`DETECTOR_PRESETS`.
    **overrides
        Fields of :class:`DetectorModel` (``delay_s=0.05``, ``miss_probability=0.1``).

    Returns
    -------
    DetectorModel
        Named ``name`` if nothing was overridden, else ``"<name>+custom"``.
    """
    if name not in DETECTOR_PRESETS:
        raise SpecificationError(f"unknown detector preset {name!r} (one of {', '.join(DETECTOR_PRESETS)})")
    allowed = {f.name for f in fields(DetectorModel)} - {"name"}
    unknown = sorted(set(overrides) - allowed)
    if unknown:
        raise SpecificationError(f"unknown detector field(s) {', '.join(unknown)}")
    base = DETECTOR_PRESETS[name]
    if not overrides:
        return base
    spread = overrides.get("delay_spread_s")
    if "delay_s" in overrides and spread is None:
        spread = min(base.delay_spread_s, overrides["delay_s"])  # keep the spread legal
        overrides = {**overrides, "delay_spread_s": spread}
    return replace(base, name=f"{name}+custom", **overrides)


@dataclass(frozen=True)
class ReactionModel:
    """Grip-force increase on detector ON: the index reference rises while ON.

    Attributes
    ----------
    step_n
        Force added per decision window while ON.
    window_s
        The decision window (thesis: 40 ms, 80 samples at 2 kHz); the reference
        rises at ``step_n / window_s`` N/s while ON, up to the actuator's maximum.
    """

    step_n: float = 1.0
    window_s: float = 0.040

    def __post_init__(self) -> None:
        _positive("reaction", "step_n", self.step_n)
        _positive("reaction", "window_s", self.window_s)

    @property
    def rate_n_per_s(self) -> float:
        """Rise rate of the index reference while ON, N/s."""
        return self.step_n / self.window_s


@dataclass(frozen=True)
class ContactModel:
    """Failure criterion: the contact has slid off the sensed pad.

    Attributes
    ----------
    travel_m
        Cumulative slip at which thumb and index lose the object (default the
        FSR 402's 12.7 mm active-area radius, the fingertip being built to its size).
    """

    travel_m: float = 6.35e-3

    def __post_init__(self) -> None:
        _positive("contact", "travel_m", self.travel_m)


@dataclass(frozen=True)
class GraspSetup:
    """Everything but the object, the speed and the control switch.

    Attributes
    ----------
    friction, grip, actuator, probe, detector, reaction, contact
        The models above (defaults as documented).
    time_step_s
        Fixed integration step (default 0.5 ms: the thesis samples at 2 kHz).
    settle_s
        Steady grasp before the first push.
    after_s
        Time simulated after the last withdrawal.
    """

    friction: FrictionModel = FrictionModel()
    grip: GripModel = GripModel()
    actuator: ActuatorModel = ActuatorModel()
    probe: ProbeModel = ProbeModel()
    detector: DetectorModel = DetectorModel()
    reaction: ReactionModel = ReactionModel()
    contact: ContactModel = ContactModel()
    time_step_s: float = 5e-4
    settle_s: float = 0.1
    after_s: float = 0.3

    def __post_init__(self) -> None:
        _positive("setup", "time_step_s", self.time_step_s)
        _positive("setup", "settle_s", self.settle_s, allow_zero=True)
        _positive("setup", "after_s", self.after_s, allow_zero=True)
        if self.time_step_s > 1e-3:
            raise SpecificationError(
                f"setup: time_step_s {self.time_step_s} s is too coarse for the stick/slip contact (<= 1 ms)")
