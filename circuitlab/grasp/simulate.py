"""Seeded batch simulation of the §4.4.4 slip-prevention trials, and the delay sweep.

Trials are a batch axis (first), integrated together with a fixed step; randomness comes from
one ``numpy.random.Generator`` seeded by ``seed``, with common random numbers across the delays
of a sweep.  The trial (probe pushes, Coulomb stick/slip, detector, reaction, failure):
docs/grasp.md, "The model".
"""

from __future__ import annotations

import math
from dataclasses import asdict, field, replace
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from circuitlab.analysis.results_export import dataframe, exact_csv_text, json_safe, write_csv
from circuitlab.budgets import require, require_memory
from circuitlab.data_classes import dataclass
from circuitlab.errors import SpecificationError, warn_numerical
from circuitlab.grasp.actuator import discretize_actuator
from circuitlab.grasp.contact import normal_forces
from circuitlab.grasp.parameters import OBJECTS, GraspObject, GraspSetup
from circuitlab.sensors.grasp import STANDARD_GRAVITY

__all__ = ["TrialOutcome", "GraspTrace", "GraspSimResult", "DelaySweep", "simulate_grasp", "sweep_delays",
           "wilson_interval"]

_Z95 = 1.959963984540054
_MAX_SLIP_EVENTS = 64
_GAP_S = 0.2  # between the withdrawal of one push and the start of the next


def wilson_interval(successes: int, n: int) -> tuple[float, float]:
    """Wilson score 95 % interval of a binomial proportion.

    Parameters
    ----------
    successes
        Count (here: failed trials).
    n
        Trials.

    >>> [round(v, 2) for v in wilson_interval(5, 6)]
    [0.44, 0.97]
    """
    if n <= 0:
        return (math.nan, math.nan)
    z = _Z95
    p = successes / n
    denominator = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    low = 0.0 if successes == 0 else max(0.0, centre - half)  # exact ends: 0/n reaches 0, n/n reaches 1
    high = 1.0 if successes == n else min(1.0, centre + half)
    return (low, high)


@dataclass(frozen=True)
class TrialOutcome:
    """One simulated trial.

    Attributes
    ----------
    index
        Trial number (0-based).
    failed
        The object slid off the pad (cumulative slip > the contact's travel) or
        was still sliding at the end.
    failure_push
        1-based push during or after which it failed (0 if it did not).
    failure_time_s
        Time of failure from the start of the first push (NaN if none).
    slip_per_push_m
        Net slip accumulated during each push and its dwell, m.
    max_slip_m
        Largest net slip reached, m.
    detected
        Whether the detector was ON at some point while the object slid.
    detection_delay_s
        From the first slip start to the first ON (NaN if never ON during slip).
    mu_static
        The trial's static friction coefficient.
    delay_s
        The detector delay drawn for the trial.
    index_force_start_n, index_force_peak_n, thumb_force_peak_n
        True normal forces (N): the index at the start of the first push (false
        positives may have raised it while settling) and the peaks.
    """

    index: int
    failed: bool
    failure_push: int
    failure_time_s: float
    slip_per_push_m: tuple[float, ...]
    max_slip_m: float
    detected: bool
    detection_delay_s: float
    mu_static: float
    delay_s: float
    index_force_start_n: float
    index_force_peak_n: float
    thumb_force_peak_n: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (NaN becomes ``None``)."""
        data = asdict(self)
        for key, value in data.items():
            if isinstance(value, float) and not math.isfinite(value):
                data[key] = None
        data["slip_per_push_m"] = list(self.slip_per_push_m)
        return data


@dataclass(frozen=True)
class GraspTrace:
    """Time series of trial 0 (for figures): forces, slip, ON and the probe force.

    Attributes
    ----------
    time
        s, from the start of the first push (negative while settling).
    thumb, index, middle
        True normal forces, N.
    slip
        Net slip of the object on the fingertips, m (positive along the push).
    on
        Detector output (0/1).
    probe_force
        Force of the probe on the object, N.
    """

    time: np.ndarray
    thumb: np.ndarray
    index: np.ndarray
    middle: np.ndarray
    slip: np.ndarray
    on: np.ndarray
    probe_force: np.ndarray

    def figure(self, *, title: str = "") -> Any:
        """Forces (top), slip and ON (bottom) against time."""
        from circuitlab.figures import new_figure

        figure, (top, bottom) = new_figure(rows=2, sharex=True, size=(7.5, 5.0))
        top.plot(self.time, self.thumb, label="thumb")
        top.plot(self.time, self.index, label="index")
        top.plot(self.time, self.middle, label="middle")
        top.plot(self.time, self.probe_force, "k:", label="probe")
        top.set_ylabel("force (N)")
        top.legend(loc="upper left", fontsize="small")
        if title:
            top.set_title(title)
        bottom.plot(self.time, self.slip * 1e3, label="slip (mm)")
        bottom.fill_between(self.time, 0, self.on * max(1.0, float(np.nanmax(self.slip * 1e3))),
                            step="post", alpha=0.2, label="detector ON")
        bottom.set_ylabel("slip (mm)")
        bottom.set_xlabel("time from first push (s)")
        bottom.legend(loc="upper left", fontsize="small")
        return figure


@dataclass(frozen=True)
class GraspSimResult:
    """Trials of one object, speed and control setting.

    Attributes
    ----------
    object, speed_m_s, control, pushes, seed
        What was run.
    setup
        The full parameter set.
    outcomes
        One :class:`TrialOutcome` per trial.
    trace
        Trial 0's time series, or ``None`` if not kept.
    """

    object: GraspObject
    speed_m_s: float
    control: bool
    pushes: int
    seed: int
    setup: GraspSetup
    outcomes: tuple[TrialOutcome, ...]
    trace: GraspTrace | None = field(default=None, compare=False)

    @property
    def n_trials(self) -> int:
        """Number of trials."""
        return len(self.outcomes)

    @property
    def failures(self) -> int:
        """Number of failed trials."""
        return sum(o.failed for o in self.outcomes)

    @property
    def failure_rate(self) -> float:
        """Fraction of failed trials."""
        return self.failures / self.n_trials

    @property
    def failure_interval(self) -> tuple[float, float]:
        """Wilson 95 % interval of the failure rate."""
        return wilson_interval(self.failures, self.n_trials)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary with per-trial outcomes (non-finite numbers as None)."""
        low, high = self.failure_interval
        return json_safe({
            "object": self.object.name, "grasp": self.object.grasp, "mass_kg": self.object.mass_kg,
            "speed_m_s": self.speed_m_s, "control": "on" if self.control else "off", "pushes": self.pushes,
            "seed": self.seed, "trials": self.n_trials, "failures": self.failures,
            "failure_rate": self.failure_rate, "failure_rate_wilson95": [low, high],
            "detector": asdict(self.setup.detector),
            "outcomes": [o.to_dict() for o in self.outcomes],
        })

    def _columns(self) -> dict[str, list[Any]]:
        names = ("index", "failed", "failure_push", "failure_time_s", "max_slip_m", "detected",
                 "detection_delay_s", "mu_static", "delay_s", "index_force_start_n", "index_force_peak_n",
                 "thumb_force_peak_n")
        return {("trial" if name == "index" else name): [getattr(o, name) for o in self.outcomes] for name in names}

    def to_csv(self, path: str | Path | None = None, *, inputs: Sequence[str | Path] = ()) -> str:
        """CSV, one row per trial (:class:`TrialOutcome` numbers, exact); atomic, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def plot(self) -> Any:
        """Trial 0's forces, slip and detector output (:meth:`GraspTrace.figure`); the Figure."""
        if self.trace is None:
            raise SpecificationError("this result kept no trace to plot: run simulate_grasp(..., keep_trace=True)")
        control = "slip control on" if self.control else "no slip control"
        return self.trace.figure(title=f"{self.object.name}, {self.speed_m_s * 100:g} cm/s, {control}")


@dataclass(frozen=True)
class DelaySweep:
    """Failure rate against the detector delay (the design curve).

    Attributes
    ----------
    delays_s
        Delays swept.
    failures
        Failed trials per delay.
    n_trials
        Trials per delay (the same trials at every delay).
    object, speed_m_s, seed, setup
        What was run.
    """

    delays_s: np.ndarray
    failures: np.ndarray
    n_trials: int
    object: GraspObject
    speed_m_s: float
    seed: int
    setup: GraspSetup

    @property
    def failure_rate(self) -> np.ndarray:
        """Failure fraction per delay."""
        return self.failures / self.n_trials

    @property
    def intervals(self) -> np.ndarray:
        """Wilson 95 % intervals, shape ``(n_delays, 2)``."""
        return np.array([wilson_interval(int(f), self.n_trials) for f in self.failures])

    def _columns(self) -> dict[str, Any]:
        intervals = self.intervals
        return {"delay_s": self.delays_s, "failures": self.failures.astype(int),
                "trials": np.full(self.delays_s.size, self.n_trials), "failure_rate": self.failure_rate,
                "wilson_low": intervals[:, 0], "wilson_high": intervals[:, 1]}

    def to_csv(self, path: str | Path | None = None, *, inputs: Sequence[str | Path] = ()) -> str:
        """CSV ``delay_s,failures,trials,failure_rate,wilson_low,wilson_high`` (exact); atomic, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary: object, speed, seed, trials and the :meth:`to_csv` columns per delay."""
        return json_safe({
            "object": self.object.name, "speed_m_s": self.speed_m_s, "seed": self.seed, "trials": self.n_trials,
            "delays_s": self.delays_s, "failures": self.failures.astype(int), "failure_rate": self.failure_rate,
            "failure_rate_wilson95": self.intervals,
        })

    def plot(self) -> Any:
        """The design curve (:meth:`figure`): failure rate with its Wilson band against the delay."""
        return self.figure()

    def figure(self) -> Any:
        """Failure rate with its Wilson band against the delay."""
        from circuitlab.figures import new_figure

        figure, axes = new_figure(size=(7.0, 4.2))
        delays_ms = self.delays_s * 1e3
        intervals = self.intervals
        axes.fill_between(delays_ms, intervals[:, 0] * 100, intervals[:, 1] * 100, alpha=0.25,
                          label="Wilson 95 %")
        axes.plot(delays_ms, self.failure_rate * 100, "o-", label=f"{self.n_trials} trials per delay")
        axes.axvline(31.01, color="grey", linestyle=":", label="thesis FSR chain, 31 ms (§4.4.2)")
        axes.set_xlabel("detection delay (ms)")
        axes.set_ylabel("failure rate (%)")
        axes.set_ylim(-2, 102)
        axes.set_title(f"{self.object.name}, {self.speed_m_s * 100:g} cm/s, slip control on")
        axes.legend(loc="upper left", fontsize="small")
        return figure


def _object(obj: GraspObject | str) -> GraspObject:
    if isinstance(obj, GraspObject):
        return obj
    if obj not in OBJECTS:
        raise SpecificationError(f"unknown object {obj!r} (one of {', '.join(OBJECTS)})")
    return OBJECTS[obj]


def simulate_grasp(obj: GraspObject | str, *, speed_m_s: float = 0.04, control: bool = True, trials: int = 6,
                   seed: int = 0, setup: GraspSetup | None = None, pushes: int | None = None,
                   keep_trace: bool = False) -> GraspSimResult:
    """Simulate ``trials`` seeded trials of one Table 4.3 condition.

    Parameters
    ----------
    obj
        A :class:`GraspObject` or a key of :data:`OBJECTS`.
    speed_m_s
        Probe speed (thesis: 0.02 or 0.04).
    control
        Slip control on (grip rises on ON) or off (references held).
    trials
        Number of trials.
    seed
        Seed of the trial draws.
    setup
        Parameters (default :class:`GraspSetup`).
    pushes
        Pushes per trial (default as in the thesis: 1 with control, 2 without).
    keep_trace
        Keep trial 0's time series.

    Examples
    --------
    >>> simulate_grasp("cup", trials=2).failures, simulate_grasp("cup", trials=2, control=False).failures
    (0, 2)
    """
    grasp_object = _object(obj)
    setup = setup or GraspSetup()
    n_pushes = pushes if pushes is not None else (1 if control else 2)
    setup = replace(setup, probe=replace(setup.probe, speed_m_s=float(speed_m_s), pushes=int(n_pushes)))
    delays = np.array([np.nan])  # NaN: draw from the detector model
    run = _run_batch(grasp_object, setup, control, trials, seed, delays, keep_trace)
    return GraspSimResult(object=grasp_object, speed_m_s=float(speed_m_s), control=bool(control),
                          pushes=int(n_pushes), seed=int(seed), setup=setup, outcomes=run["outcomes"][0],
                          trace=run["trace"])


def sweep_delays(obj: GraspObject | str, delays_s: Sequence[float], *, speed_m_s: float = 0.04, trials: int = 50,
                 seed: int = 0, setup: GraspSetup | None = None) -> DelaySweep:
    """Failure rate with slip control against a fixed detection delay (miss and false-positive figures kept).

    Parameters
    ----------
    obj, delays_s
        Object (as for :func:`simulate_grasp`), and the delays, s (>= 0), each without spread.
    speed_m_s, trials, seed, setup
        As for :func:`simulate_grasp` (one push; the same trials for every delay).
    """
    grasp_object = _object(obj)
    setup = setup or GraspSetup()
    setup = replace(setup, probe=replace(setup.probe, speed_m_s=float(speed_m_s), pushes=1))
    delays = np.asarray(delays_s, dtype=float)
    if delays.ndim != 1 or delays.size == 0 or np.any(~np.isfinite(delays)) or np.any(delays < 0):
        raise SpecificationError("delays must be a non-empty list of finite values >= 0 s")
    run = _run_batch(grasp_object, setup, True, trials, seed, delays, False)
    failures = np.array([sum(o.failed for o in row) for row in run["outcomes"]])
    return DelaySweep(delays_s=delays, failures=failures, n_trials=int(trials), object=grasp_object,
                      speed_m_s=float(speed_m_s), seed=int(seed), setup=setup)


def _schedule(setup: GraspSetup) -> tuple[np.ndarray, float]:
    """Start times of the pushes (from the first push) and the end time."""
    probe = setup.probe
    period = probe.push_duration_s + probe.dwell_s + _GAP_S
    starts = np.arange(probe.pushes) * period
    end = starts[-1] + probe.push_duration_s + probe.dwell_s + setup.after_s
    return starts, end


def _run_batch(grasp_object: GraspObject, setup: GraspSetup, control: bool, trials: int, seed: int,
               delays: np.ndarray, keep_trace: bool) -> dict[str, Any]:
    if not isinstance(trials, (int, np.integer)) or trials < 1:
        raise SpecificationError(f"trials must be a whole number >= 1, got {trials!r}")
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise SpecificationError(f"seed must be a whole number >= 0, got {seed!r}")
    dt = setup.time_step_s
    mass = grasp_object.mass_kg
    probe, detector, friction = setup.probe, setup.detector, setup.friction
    omega = math.sqrt(probe.stiffness_n_per_m / mass)
    if omega * dt > 1.0:
        raise SpecificationError(
            f"the probe contact oscillates at {omega / (2 * math.pi):.4g} Hz, too fast for the "
            f"{dt:g} s step (omega*dt = {omega * dt:.3g} > 1); lower time_step_s")
    if omega * dt > 0.2:
        warn_numerical(f"the probe contact oscillates at {omega / (2 * math.pi):.4g} Hz, resolved by only "
                       f"{2 * math.pi / (omega * dt):.3g} steps per period; results may depend on time_step_s")
    starts, end = _schedule(setup)
    n_steps = int(math.ceil((setup.settle_s + end) / dt)) + 1
    n_delays, n_trials = delays.size, int(trials)
    batch = n_delays * n_trials
    require_memory(8.0 * batch * 64 + (n_steps * n_trials * 9 if detector.false_positive_percent > 0 else 0),
                   "the grasp simulation")

    # ---- per-trial random draws (common to every delay) ----------------------------------
    rng = np.random.default_rng(int(seed))
    mu_s = friction.static_median * np.exp(friction.static_log_sigma * rng.standard_normal(n_trials))
    force_error = 1.0 + setup.grip.force_error_sigma * rng.standard_normal((n_trials, 2))
    delay_u = rng.uniform(-1.0, 1.0, n_trials)
    miss_u = rng.random((n_trials, _MAX_SLIP_EVENTS))
    hold_steps = max(1, int(round(detector.hold_s / dt)))
    fp_active = None
    if detector.false_positive_percent > 0:
        rate = -math.log1p(-detector.false_positive_percent / 100.0) / detector.hold_s
        starts_fp = rng.random((n_steps, n_trials)) < rate * dt
        count = np.cumsum(starts_fp, axis=0, dtype=np.int32)
        lagged = np.zeros_like(count)
        lagged[hold_steps:] = count[:-hold_steps]
        fp_active = (count - lagged) > 0
    # ---- batch arrays: index b = delay_index * n_trials + trial ------------------------
    trial_of = np.tile(np.arange(n_trials), n_delays)
    mu_static = mu_s[trial_of]
    mu_kinetic = friction.kinetic_ratio * mu_static
    error_index, error_middle = force_error[trial_of, 0], force_error[trial_of, 1]
    drawn = np.maximum(0.0, detector.delay_s + detector.delay_spread_s * delay_u)[trial_of]
    fixed = np.repeat(delays, n_trials)
    delay = np.where(np.isnan(fixed), drawn, fixed)
    delay_steps = np.rint(delay / dt).astype(np.int64)
    history_length = int(delay_steps.max()) + 1
    require_memory(float(history_length) * batch, "the detector delay line of the grasp simulation")
    history = np.zeros((history_length, batch), dtype=bool)

    finger = discretize_actuator(setup.actuator, dt)
    # the normal equilibrium (eq. 2.17 for the tripod) is linear: evaluate it once on unit forces
    thumb_per_index = float(normal_forces(grasp_object.grasp, 1.0, 0.0)[0])
    thumb_per_middle = float(normal_forces(grasp_object.grasp, 0.0, 1.0)[0])
    middle_in_contact = float(normal_forces(grasp_object.grasp, 0.0, 1.0)[2])
    reference = np.full(batch, setup.grip.reference_n)
    middle_reference = np.full(batch, setup.grip.reference_n)
    state_index = finger.steady_state(reference)
    state_middle = finger.steady_state(middle_reference)
    gravity = mass * STANDARD_GRAVITY  # along +z (down)
    sign = 1.0 if probe.direction == "down" else -1.0
    damping = probe.damping_ratio * 2.0 * math.sqrt(probe.stiffness_n_per_m * mass)

    z = np.zeros(batch)
    w = np.zeros(batch)
    stick_z = np.zeros(batch)
    origin = np.zeros(batch)
    was_slipping = np.zeros(batch, dtype=bool)
    event_count = np.zeros(batch, dtype=np.int64)
    event_missed = np.zeros(batch, dtype=bool)
    last_seen = np.full(batch, -np.inf)
    failed = np.zeros(batch, dtype=bool)
    failure_time = np.full(batch, np.nan)
    failure_push = np.zeros(batch, dtype=np.int64)
    max_slip = np.zeros(batch)
    first_slip = np.full(batch, np.nan)
    first_on_in_slip = np.full(batch, np.nan)
    push_start_z = np.zeros((probe.pushes, batch))
    push_end_z = np.zeros((probe.pushes, batch))
    index_start = index_peak = thumb_peak = None
    trace_rows: list[tuple[float, ...]] = []
    push_length = probe.push_duration_s
    contact_end = push_length + probe.dwell_s
    batch_index = np.arange(batch)

    for k in range(n_steps):
        t = k * dt - setup.settle_s
        # push schedule: which push (if any) is on, and where its set point is
        offsets = t - starts
        active = np.nonzero((offsets >= 0) & (offsets < contact_end))[0]
        push = int(active[0]) if active.size else -1
        if push >= 0 and k > 0 and (k - 1) * dt - setup.settle_s < starts[push]:
            origin = z.copy()  # the push starts at contact, at the object's current position
            push_start_z[push] = z
        # finger forces
        state_index, index_out = finger.step(state_index, reference)
        state_middle, middle_out = finger.step(state_middle, middle_reference)
        index_force = index_out * error_index
        middle_force = middle_out * error_middle
        thumb = thumb_per_index * index_force + thumb_per_middle * middle_force
        index_n, middle_n = index_force, middle_force * middle_in_contact
        total_normal = thumb + index_n + middle_n
        if index_peak is None:
            index_peak, thumb_peak = index_n.copy(), thumb.copy()
        else:
            np.maximum(index_peak, index_n, out=index_peak)
            np.maximum(thumb_peak, thumb, out=thumb_peak)
        if index_start is None and t >= 0.0:
            index_start = index_n.copy()  # at the start of the first push
        # probe force (a spring-damper pushing only, along `sign`)
        if push >= 0:
            travel = min(offsets[push], push_length) * probe.speed_m_s
            set_velocity = probe.speed_m_s if offsets[push] < push_length else 0.0
            compression = sign * (origin + sign * travel - z)
            push_force = probe.stiffness_n_per_m * compression + damping * (set_velocity - sign * w)
            probe_force = sign * np.maximum(push_force, 0.0) * (compression > 0)
        else:
            probe_force = np.zeros(batch)
        applied = gravity + probe_force
        # Coulomb stick/slip, semi-implicit
        static_limit = mu_static * total_normal
        kinetic = mu_kinetic * total_normal
        stuck = w == 0.0
        breaks = stuck & (np.abs(applied) > static_limit)
        direction = np.where(stuck, np.sign(applied), np.sign(w))
        acceleration = np.where(stuck & ~breaks, 0.0, (applied - direction * kinetic) / mass)
        new_w = w + acceleration * dt
        reversed_ = (~stuck) & (new_w * w <= 0.0)
        new_w[reversed_] = 0.0
        new_w[failed] = 0.0  # a failed trial's object has left the grasp: stop following it
        z = z + new_w * dt
        restuck = (new_w == 0.0) & (w != 0.0)
        stick_z[restuck] = z[restuck]
        w = new_w
        # slip truth (movement since the last stick beyond the slip-start distance)
        slipping = (w != 0.0) & (np.abs(z - stick_z) >= detector.slip_start_m)
        onset = slipping & ~was_slipping
        if onset.any():
            events = np.minimum(event_count[onset], _MAX_SLIP_EVENTS - 1)
            event_missed[onset] = miss_u[trial_of[onset], events] < detector.miss_probability
            event_count[onset] += 1
            first = onset & np.isnan(first_slip)
            first_slip[first] = t
        was_slipping = slipping
        # detector: delayed truth, held for the decision window, plus false positives
        history[k % history_length] = slipping & ~event_missed
        seen = history[(k - delay_steps) % history_length, batch_index] & (k >= delay_steps)
        last_seen[seen] = t
        on = (t - last_seen) <= detector.hold_s
        if fp_active is not None:
            on = on | fp_active[k, trial_of]
        fresh = on & np.isnan(first_on_in_slip) & ~np.isnan(first_slip)
        first_on_in_slip[fresh] = t
        # reaction: the index reference rises while ON
        if control:
            reference = np.minimum(reference + on * (setup.reaction.rate_n_per_s * dt), setup.actuator.max_force_n)
        # failure: the contact has slid off the pad
        net = np.abs(z)
        np.maximum(max_slip, net, out=max_slip)
        newly = (~failed) & (net > setup.contact.travel_m)
        if newly.any():
            failed |= newly
            failure_time[newly] = t
            current = int(np.searchsorted(starts, t, side="right"))
            failure_push[newly] = max(current, 1)
        if push >= 0:
            push_end_z[push] = z
        if keep_trace:
            trace_rows.append((t, thumb[0], index_n[0], middle_n[0], z[0] * sign, float(on[0]), probe_force[0]))

    still = (~failed) & (w != 0.0)
    failed |= still
    failure_time[still] = end
    failure_push[still] = probe.pushes
    slip_per_push = (push_end_z - push_start_z) * sign
    outcomes = []
    for d in range(n_delays):
        row = []
        for i in range(n_trials):
            b = d * n_trials + i
            onset_time = first_slip[b]
            on_time = first_on_in_slip[b]
            row.append(TrialOutcome(
                index=i, failed=bool(failed[b]), failure_push=int(failure_push[b]) if failed[b] else 0,
                failure_time_s=float(failure_time[b]),
                slip_per_push_m=tuple(float(v) for v in slip_per_push[:, b]),
                max_slip_m=float(max_slip[b]), detected=bool(np.isfinite(on_time)),
                detection_delay_s=float(on_time - onset_time) if np.isfinite(on_time) else math.nan,
                mu_static=float(mu_static[b]), delay_s=float(delay[b]),
                index_force_start_n=float(index_start[b]), index_force_peak_n=float(index_peak[b]),
                thumb_force_peak_n=float(thumb_peak[b]),
            ))
        outcomes.append(tuple(row))
    trace = None
    if keep_trace:
        columns = np.array(trace_rows).T
        trace = GraspTrace(time=columns[0], thumb=columns[1], index=columns[2], middle=columns[3],
                           slip=columns[4], on=columns[5], probe_force=columns[6] * sign)
    return {"outcomes": outcomes, "trace": trace}
