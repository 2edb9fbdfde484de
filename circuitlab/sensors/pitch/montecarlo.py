"""The thesis' Monte Carlo of the pitch estimator (§3.5, Fig. 3.16-3.17).

Actual pitches ("ADP") 0.05-2.5 mm in 0.01 mm steps (246 values) × 500 iterations; white
Gaussian noise at a given S/N perturbs the quantities the phases are computed from; the error is
recognized − actual and the "error modulus" is its magnitude over the largest one of the
simulation (§3.5).  The readings (what the noise perturbs, how S/N maps to σ, the initial
phase, the a-priori bounds) are the options of :func:`pitch_monte_carlo`; docs/pitch.md argues
the defaults.  Iterations are an array axis: every draw is made up front from one seeded
generator, so the result depends on the seed only, not on the chunking.
"""

from __future__ import annotations

import io
import os
import math
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from circuitlab.analysis.results_export import write_csv
from circuitlab.budgets import require_memory
from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError
from circuitlab.sensors.pitch.estimate import TWO_PI, PhaseNoise, alias_limit, estimate_pitch

__all__ = ["THESIS_PITCHES", "PERTURBATIONS", "noise_model", "perturbed_phases",
           "pitch_monte_carlo", "PitchMonteCarlo"]

#: Actual pitches of the thesis' simulation: 0.05-2.5 mm in 0.01 mm steps (§3.5), m.
THESIS_PITCHES = np.round(0.05 + 0.01 * np.arange(246), 2) * 1e-3

#: What the noise perturbs: each phase difference's own noisy pitch (default), one noisy pitch
#: for both, each spacing, or each unit's phase.
PERTURBATIONS = ("pitch", "pitch-shared", "spacing", "phase")

_CHUNK = 8192  # phase triples per estimator call (~90 MB of candidate arrays at the thesis bounds)


def noise_model(perturb: str, snr_db: float, dp_values: Any, *, snr_reference: str = "ramp") -> PhaseNoise:
    """The noise of a perturbation at ``snr_db``, as :class:`PhaseNoise`.

    Parameters
    ----------
    perturb
        One of :data:`PERTURBATIONS`.
    snr_db
        Signal-to-noise ratio, dB (amplitude: ``σ = signal_rms · 10**(−snr/20)``).
    dp_values
        The simulated pitches, m (the "signal" of the ramp reference).
    snr_reference
        ``"ramp"``: the signal is the whole ADP ramp of Fig. 3.16, so σ is one constant
        (``rms(ramp)·10**(−snr/20)``, white over the ramp); ``"value"``: each pitch is its own
        signal (σ proportional to the pitch).  Only the pitch perturbations use it.
    """
    if perturb not in PERTURBATIONS:
        raise AnalysisError(f"unknown perturbation {perturb!r} (one of {', '.join(PERTURBATIONS)})")
    if snr_reference not in ("ramp", "value"):
        raise AnalysisError(f"unknown S/N reference {snr_reference!r} (ramp or value)")
    if not math.isfinite(snr_db):
        raise AnalysisError(f"the S/N must be a finite number of dB, got {snr_db!r}")
    ratio = 10.0 ** (-snr_db / 20.0)
    if perturb in ("pitch", "pitch-shared"):
        shared = perturb == "pitch-shared"
        if snr_reference == "ramp":
            rms = float(np.sqrt(np.mean(np.square(np.asarray(dp_values, dtype=float)))))
            return PhaseNoise(pitch_sigma=rms * ratio, pitch_shared=shared)
        return PhaseNoise(pitch_relative=ratio, pitch_shared=shared)
    if perturb == "spacing":
        return PhaseNoise(spacing_relative=ratio)
    # a phasor with complex noise of relative rms `ratio`: phase error ratio/√2 (small angles)
    return PhaseNoise(phase_sigma=ratio / math.sqrt(2.0))


def perturbed_phases(dp: Any, dx12: float, dx23: float, noise: PhaseNoise, normals: Any,
                     phase0: Any) -> np.ndarray:
    """Wrapped phases (eq. 3.2, 3.4) computed from perturbed quantities.

    Parameters
    ----------
    dp, phase0
        Actual pitch, m, and phase of unit 1 before noise, rad, each of shape ``S``.
    dx12, dx23
        Spacings, m.
    noise, normals
        Noise of :func:`noise_model`; standard normal draws ``S + (3,)`` (two used for pitch and spacing).

    Returns
    -------
    numpy.ndarray
        Phases in ``[0, 2π)``, shape ``S + (3,)``.
    """
    dp = np.asarray(dp, dtype=float)
    normals = np.asarray(normals, dtype=float)
    sigma = np.hypot(noise.pitch_sigma, noise.pitch_relative * dp)
    first = normals[..., 0]
    second = first if noise.pitch_shared else normals[..., 1]
    dp12, dp23 = dp + sigma * first, dp + sigma * second
    x12 = dx12 * (1.0 + noise.spacing_relative * normals[..., 0])
    x23 = dx23 * (1.0 + noise.spacing_relative * normals[..., 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        phi1 = np.asarray(phase0, dtype=float) + 0.0 * dp
        phi2 = phi1 - TWO_PI * x12 / dp12
        phi3 = phi2 - TWO_PI * x23 / dp23
    phases = np.stack([phi1, phi2, phi3], axis=-1)
    if noise.phase_sigma:
        phases = phases + noise.phase_sigma * normals
    # a draw that puts a noisy pitch at 0 has no phase: keep it, as a phase of 0 (probability 0)
    return np.mod(np.where(np.isfinite(phases), phases, 0.0), TWO_PI)


@dataclass(frozen=True)
class PitchMonteCarlo:
    """Result of :func:`pitch_monte_carlo`: recognized pitches, axes (pitch, iteration).

    Attributes
    ----------
    dx12, dx23
        Spacings, m.
    dp_values
        Actual pitches, m, shape ``(n,)``.
    recognized
        Recognized pitches, m, shape ``(n, iterations)`` (NaN: no allowed candidate).
    iterations, seed, snr_db, perturb, snr_reference, rule, z
        The run's settings.
    dp_min, dp_max
        A-priori bounds given to the estimator, m.
    noise
        The noise model (generation and estimator alike).
    """

    dx12: float
    dx23: float
    dp_values: np.ndarray
    recognized: np.ndarray
    iterations: int
    seed: int | None
    snr_db: float
    perturb: str
    snr_reference: str
    rule: str
    z: float
    dp_min: float
    dp_max: float
    noise: PhaseNoise

    @property
    def errors(self) -> np.ndarray:
        """Recognized − actual pitch, m, shape ``(n, iterations)`` (§3.5)."""
        return self.recognized - self.dp_values[:, None]

    @property
    def max_error(self) -> float:
        """Largest ``|error|`` of the simulation, m (the normaliser of Fig. 3.17)."""
        return float(np.nanmax(np.abs(self.errors)))

    @property
    def error_modulus(self) -> np.ndarray:
        """``|error| / max |error|`` (Fig. 3.17), shape ``(n, iterations)``."""
        scale = self.max_error
        return np.abs(self.errors) / scale if scale > 0 else np.zeros_like(self.errors)

    def gross_fraction(self, modulus: float = 0.1) -> np.ndarray:
        """Fraction of iterations per pitch, shape ``(n,)``, whose error modulus exceeds ``modulus``
        (0.1: a tenth of the largest error); an iteration without an allowed candidate counts as gross."""
        gross = np.where(np.isfinite(self.recognized), self.error_modulus > modulus, True)
        return gross.mean(axis=1)

    def significant_until(self, *, modulus: float = 0.1, fraction: float = 0.05) -> float:
        """Largest actual pitch, m, whose :meth:`gross_fraction` at ``modulus`` reaches ``fraction`` (NaN if none)."""
        # fraction 5 %: well above the 0.27 % of true solutions a 3σ acceptance test rejects by itself
        significant = self.gross_fraction(modulus) >= fraction
        return float(self.dp_values[significant].max()) if significant.any() else math.nan

    def statistics(self) -> dict[str, np.ndarray]:
        """Per-pitch statistics of the error, each of shape ``(n,)`` (m unless a fraction).

        Returns
        -------
        dict
            ``dp``, ``mean_error``, ``std_error``, ``mean_abs_error``, ``p95_abs_error``,
            ``max_abs_error``, ``gross_fraction`` (modulus > 0.1), ``not_found_fraction``.
        """
        errors = self.errors
        magnitude = np.abs(errors)
        with np.errstate(invalid="ignore"):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # an all-NaN row gives NaN
                return {
                    "dp": self.dp_values,
                    "mean_error": np.nanmean(errors, axis=1),
                    "std_error": np.nanstd(errors, axis=1),
                    "mean_abs_error": np.nanmean(magnitude, axis=1),
                    "p95_abs_error": np.nanpercentile(magnitude, 95, axis=1),
                    "max_abs_error": np.nanmax(magnitude, axis=1),
                    "gross_fraction": self.gross_fraction(),
                    "not_found_fraction": (~np.isfinite(self.recognized)).mean(axis=1),
                }

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary: settings, the largest error and the significance boundary (m)."""
        until = self.significant_until()
        return {
            "dx12": self.dx12, "dx23": self.dx23, "snr_db": self.snr_db, "perturb": self.perturb,
            "snr_reference": self.snr_reference, "rule": self.rule, "z": self.z,
            "iterations": self.iterations, "seed": self.seed, "pitches": int(self.dp_values.size),
            "dp_min": self.dp_min, "dp_max": self.dp_max,
            "pitch_sigma": self.noise.pitch_sigma, "pitch_relative": self.noise.pitch_relative,
            "spacing_relative": self.noise.spacing_relative, "phase_sigma": self.noise.phase_sigma,
            "max_error": self.max_error,
            "significant_until": None if math.isnan(until) else until,
            "alias_limit": alias_limit(self.dx12, self.dx23, self.dp_max),
            "gross_fraction_overall": float(self.gross_fraction().mean()),
            "not_found_fraction": float((~np.isfinite(self.recognized)).mean()),
        }

    def to_csv(self, path: str | os.PathLike[str] | None = None, *,
               inputs: Sequence[str | os.PathLike[str]] = ()) -> str:
        """Per-pitch statistics as CSV text (mm); atomic to ``path``, never onto ``inputs``."""
        stats = self.statistics()
        columns = list(stats)
        buffer = io.StringIO()
        buffer.write(",".join("dp_mm" if c == "dp" else (c if "fraction" in c else f"{c}_mm") for c in columns) + "\n")
        for row in range(self.dp_values.size):
            values = [stats[c][row] * (1.0 if "fraction" in c else 1e3) for c in columns]
            buffer.write(",".join(f"{v:.6g}" for v in values) + "\n")
        return write_csv(buffer.getvalue(), path, inputs)

    def figure(self, *, ax: Any = None) -> Any:
        """Fig. 3.17: error modulus against the actual pitch, every iteration a dot.

        Parameters
        ----------
        ax
            Axes to draw into (default a new figure).
        """
        from circuitlab.figures import new_figure

        if ax is None:
            figure, ax = new_figure(size=(7.5, 4.5))
        else:
            figure = ax.figure
        modulus = self.error_modulus
        adp = np.broadcast_to(self.dp_values[:, None] * 1e3, modulus.shape)
        finite = np.isfinite(modulus)
        ax.plot(adp[finite], modulus[finite], ".", ms=1.5, color="#2e86c1", alpha=0.35,
                rasterized=True, label=f"{self.iterations} iterations per ADP")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # an ADP without any estimate
            upper = np.nanpercentile(np.where(finite, modulus, np.nan), 99, axis=1)
        ax.plot(self.dp_values * 1e3, upper, color="black", lw=0.9, label="99th percentile per ADP")
        until = self.significant_until()
        if math.isfinite(until):
            ax.axvline(until * 1e3, color="#c0392b", ls="--", lw=1.2,
                       label=f"≥5 % gross errors up to {until * 1e3:.2f} mm")
        limit = alias_limit(self.dx12, self.dx23, self.dp_max)
        if self.dp_values[0] < limit < self.dp_values[-1]:
            ax.axvline(limit * 1e3, color="#7f8c8d", ls=":", lw=1.2,
                       label=f"k−1 alias limit {limit * 1e3:.3f} mm")
        ax.set_xlabel("actual Δp (ADP), mm")
        ax.set_ylabel("error modulus |error| / max |error|")
        ax.set_ylim(-0.02, 1.05)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, framealpha=0.85, loc="upper right")
        ax.set_title(f"ΔX12 = {self.dx12 * 1e3:.4g} mm, ΔX23 = {self.dx23 * 1e3:.4g} mm, "
                     f"S/N {self.snr_db:g} dB ({self.perturb} noise), max error {self.max_error * 1e3:.3g} mm",
                     fontsize=9)
        return figure


def pitch_monte_carlo(dx12: float, dx23: float, *, dp_values: Any = None, iterations: int = 500,
                      snr_db: float = 35.0, perturb: str = "pitch", snr_reference: str = "ramp",
                      seed: int | None = 0, dp_min: float | None = None, dp_max: float | None = None,
                      rule: str = "first", z: float = 3.0, noise: PhaseNoise | None = None,
                      progress: Callable[[int, int], None] | None = None) -> PitchMonteCarlo:
    """Run the thesis' Monte Carlo of the pitch estimator (§3.5).

    Parameters
    ----------
    dx12, dx23
        Spacings, m.
    dp_values
        Actual pitches, m (default :data:`THESIS_PITCHES`, 0.05-2.5 mm by 0.01 mm).
    iterations, snr_db
        Noise draws per pitch, and signal-to-noise ratio, dB (thesis: 500 and 35 dB).
    perturb, snr_reference
        What the noise perturbs (:data:`PERTURBATIONS`), and ``"ramp"`` or ``"value"`` (:func:`noise_model`).
    seed
        Seed of :func:`numpy.random.default_rng`; the whole result follows from it.
    dp_min, dp_max
        A-priori bounds given to the estimator, m (default: the simulated range).
    rule, z
        Selection rule and acceptance width of :func:`estimate_pitch`.
    noise
        The noise itself, instead of ``perturb``, ``snr_db``, ``snr_reference`` (e.g. the thesis ramp's σ).
    progress
        Called as ``progress(done, total)`` in phase triples after each chunk.

    Raises
    ------
    AnalysisError
        For non-positive pitches or iteration counts.
    circuitlab.budgets.BudgetError
        When the iterations × pitches would exceed the memory budget.
    """
    dp_values = THESIS_PITCHES if dp_values is None else np.asarray(dp_values, dtype=float).ravel()
    if dp_values.size == 0 or not np.all(np.isfinite(dp_values)) or np.any(dp_values <= 0):
        raise AnalysisError("the simulated pitches must be positive finite numbers of m")
    iterations = int(iterations)
    if iterations < 1:
        raise AnalysisError(f"iterations must be >= 1, got {iterations}")
    total = dp_values.size * iterations
    # draws (3 normals + 1 phase), results, errors and statistics: ~12 float64 per triple
    require_memory(12.0 * 8.0 * total, f"the pitch Monte Carlo ({dp_values.size} pitches x {iterations} iterations)")
    dp_min = float(dp_values.min()) if dp_min is None else float(dp_min)
    dp_max = float(dp_values.max()) if dp_max is None else float(dp_max)
    if noise is None:
        noise = noise_model(perturb, snr_db, dp_values, snr_reference=snr_reference)
    rng = np.random.default_rng(seed)
    phase0 = rng.uniform(0.0, TWO_PI, size=(dp_values.size, iterations))  # the time origin (eq. 3.6, h)
    normals = rng.standard_normal(size=(dp_values.size, iterations, 3))
    actual = np.broadcast_to(dp_values[:, None], phase0.shape).ravel()
    phases = perturbed_phases(actual, dx12, dx23, noise, normals.reshape(-1, 3), phase0.ravel())
    recognized = np.empty(total)
    for start in range(0, total, _CHUNK):
        stop = min(start + _CHUNK, total)
        estimate = estimate_pitch(phases[start:stop], dx12, dx23, dp_min=dp_min, dp_max=dp_max,
                                  noise=noise, z=z, rule=rule)
        recognized[start:stop] = estimate.dp
        if progress is not None:
            progress(stop, total)
    return PitchMonteCarlo(
        dx12=float(dx12), dx23=float(dx23), dp_values=dp_values, recognized=recognized.reshape(phase0.shape),
        iterations=iterations, seed=seed, snr_db=float(snr_db), perturb=perturb, snr_reference=snr_reference,
        rule=rule, z=float(z), dp_min=dp_min, dp_max=dp_max, noise=noise)
