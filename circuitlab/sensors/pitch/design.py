"""Which unit spacings recognize a pitch range best at a given S/N (the design question of §3.5).

:func:`rank_spacings` runs the estimator on noise-free phases shifted along the one direction
that changes the consistency residual, and a 1-D quadrature over that shift gives, per pair
``(ΔX12, ΔX23)``, the probability of a wrong candidate and the expected aliasing error,
deterministically.  Why that suffices and how it is checked against the Monte Carlo:
docs/pitch.md, "Spacing design".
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
from circuitlab.errors import AnalysisError, NumericalWarning, warn_numerical
from circuitlab.sensors.pitch.estimate import (
    PhaseNoise,
    estimate_pitch,
    inconsistency_direction,
    noise_sigmas,
    phases_from_pitch,
)
from circuitlab.sensors.pitch.montecarlo import noise_model

__all__ = ["SpacingRanking", "rank_spacings", "aliasing_errors"]

_NODES = np.linspace(-4.0, 4.0, 41)  # ε in units of σ_ε; the step function of ε is resolved to 0.2 σ
_WEIGHTS = np.exp(-0.5 * _NODES**2) / np.sum(np.exp(-0.5 * _NODES**2))


def aliasing_errors(dx12: float, dx23: float, dp_values: Any, noise: PhaseNoise, *, dp_min: float,
                    dp_max: float, z: float = 3.0, rule: str = "first") -> tuple[np.ndarray, np.ndarray]:
    """Expected ``|recognized − actual|`` from aliasing, and the probability of a wrong candidate.

    Parameters
    ----------
    dx12, dx23, dp_values
        Spacings and actual pitches (shape ``(n,)``), m.
    noise
        The phase noise (as generated and as assumed by the estimator).
    dp_min, dp_max, z, rule
        A-priori bounds (m) and options of :func:`~circuitlab.sensors.pitch.estimate.estimate_pitch`.

    Returns
    -------
    (expected_error, wrong_probability)
        Shape ``(n,)``; error in m (a candidate not found counts as an error of the pitch itself).

    Examples
    --------
    A wrong candidate becomes likely as the phase noise grows (1 mm pitch, 2.3/2.5 mm spacings):

    >>> def wrong(sigma):
    ...     return aliasing_errors(2.3e-3, 2.5e-3, [1e-3], PhaseNoise(phase_sigma=sigma),
    ...                            dp_min=5e-5, dp_max=2.5e-3)[1][0]
    >>> bool(wrong(0.001) < 0.01), bool(wrong(0.3) > 0.9)
    (True, True)
    """
    dp_values = np.asarray(dp_values, dtype=float).ravel()
    sigma_r, _ = noise_sigmas(noise, dp_values, dx12, dx23)
    epsilon = sigma_r[:, None] * _NODES[None, :]                                 # (n, Q)
    phases = phases_from_pitch(dp_values, dx12, dx23)[:, None, :] \
        + epsilon[..., None] * inconsistency_direction(dx12, dx23)               # (n, Q, 3)
    result = estimate_pitch(phases, dx12, dx23, dp_min=dp_min, dp_max=dp_max, noise=noise, z=z, rule=rule)
    error = np.where(result.found, np.abs(result.dp - dp_values[:, None]), dp_values[:, None])
    # the shift along the inconsistency direction leaves the fitted pitch unchanged, so the right
    # candidate errs by rounding only and anything above a millionth of the pitch is an alias
    wrong = error > 1e-6 * dp_values[:, None]
    return error @ _WEIGHTS, wrong.astype(float) @ _WEIGHTS


@dataclass(frozen=True)
class SpacingRanking:
    """Result of :func:`rank_spacings`, pairs sorted best first.

    Attributes
    ----------
    dx12, dx23
        Spacings of each pair, m, shape ``(P,)``.
    worst_error
        Largest expected aliasing error over the pitch range, m.
    mean_error
        Expected aliasing error averaged over the pitch range, m.
    worst_wrong_probability
        Largest probability over the range of recognizing a wrong candidate.
    dp_values
        Pitches evaluated, m.
    snr_db, perturb, snr_reference, rank_by
        The settings.
    """

    dx12: np.ndarray
    dx23: np.ndarray
    worst_error: np.ndarray
    mean_error: np.ndarray
    worst_wrong_probability: np.ndarray
    dp_values: np.ndarray
    snr_db: float
    perturb: str
    snr_reference: str
    rank_by: str

    def top(self, count: int = 10) -> list[dict[str, float]]:
        """The ``count`` best pairs as dicts (spacings and errors in m, probabilities)."""
        return [{"dx12": float(self.dx12[i]), "dx23": float(self.dx23[i]),
                 "worst_error": float(self.worst_error[i]), "mean_error": float(self.mean_error[i]),
                 "worst_wrong_probability": float(self.worst_wrong_probability[i])}
                for i in range(min(count, self.dx12.size))]

    def lookup(self, dx12: float, dx23: float) -> dict[str, float]:
        """The entry of the grid pair nearest the spacings ``dx12, dx23`` (m), with its rank (1 = best)."""
        index = int(np.argmin(np.hypot(self.dx12 - dx12, self.dx23 - dx23)))
        entry = self.top(self.dx12.size)[index]
        entry["rank"] = index + 1
        return entry

    def to_csv(self, path: str | os.PathLike[str] | None = None, *,
               inputs: Sequence[str | os.PathLike[str]] = ()) -> str:
        """All pairs, best first, as CSV text (mm and probabilities); atomic to ``path``, never onto ``inputs``."""
        buffer = io.StringIO()
        buffer.write("rank,dx12_mm,dx23_mm,worst_error_mm,mean_error_mm,worst_wrong_probability\n")
        for i in range(self.dx12.size):
            buffer.write(f"{i + 1},{self.dx12[i] * 1e3:.6g},{self.dx23[i] * 1e3:.6g},"
                         f"{self.worst_error[i] * 1e3:.6g},{self.mean_error[i] * 1e3:.6g},"
                         f"{self.worst_wrong_probability[i]:.6g}\n")
        return write_csv(buffer.getvalue(), path, inputs)


def rank_spacings(dp_range: tuple[float, float], snr_db: float, *, dx_range: tuple[float, float] = (1.0e-3, 4.0e-3),
                  step: float = 0.1e-3, pitches: int = 25, perturb: str = "pitch", snr_reference: str = "ramp",
                  z: float = 3.0, rule: str = "first", rank_by: str = "worst",
                  progress: Callable[[int, int], None] | None = None) -> SpacingRanking:
    """Rank unit spacings on a placement grid by the aliasing error over a pitch range.

    Parameters
    ----------
    dp_range
        ``(dp_min, dp_max)``: the pitches to recognize, m; also the estimator's a-priori bounds.
    snr_db
        Signal-to-noise ratio, dB.
    dx_range
        Smallest and largest spacing allowed for either ``ΔX12`` or ``ΔX23``, m.
    step
        Placement grid, m (0.1 mm).
    pitches
        Pitches evaluated, evenly spaced over ``dp_range``.
    perturb, snr_reference
        The noise reading (:func:`~circuitlab.sensors.pitch.montecarlo.noise_model`); with
        ``"ramp"`` the ramp is the evaluated pitches.
    z, rule
        As for :func:`~circuitlab.sensors.pitch.estimate.estimate_pitch`.
    rank_by
        ``"worst"`` (largest expected error over the range, then the mean) or ``"mean"``.
    progress
        Called as ``progress(done, total)`` in pairs.

    Raises
    ------
    AnalysisError
        For an empty or non-positive range, grid or pitch count.
    """
    dp_min, dp_max = (float(v) for v in dp_range)
    if not (0 < dp_min < dp_max < math.inf):
        raise AnalysisError(f"the pitch range must be 0 < min < max, got {dp_min!r}..{dp_max!r} m")
    low, high = (float(v) for v in dx_range)
    if not (0 < low <= high < math.inf) or not (math.isfinite(step) and step > 0):
        raise AnalysisError("the spacing range must be 0 < min <= max and the step positive")
    if rank_by not in ("worst", "mean"):
        raise AnalysisError(f"unknown ranking {rank_by!r} (worst or mean)")
    if int(pitches) < 2:
        raise AnalysisError("at least 2 pitches are needed to cover the range")
    # + 1e-9: a range of a whole number of steps keeps its upper end despite float rounding
    grid = low + step * np.arange(int(math.floor((high - low) / step + 1e-9)) + 1)
    first, second = (g.ravel() for g in np.meshgrid(grid, grid, indexing="ij"))
    dp_values = np.linspace(dp_min, dp_max, int(pitches))
    noise = noise_model(perturb, snr_db, dp_values, snr_reference=snr_reference)
    candidates = high * (1.0 / dp_min) + 8
    require_memory(8.0 * first.size * 3, "the spacing ranking")
    require_memory(8.0 * dp_values.size * _NODES.size * candidates * 14, "one pair of the spacing ranking")
    worst = np.empty(first.size)
    mean = np.empty(first.size)
    wrong = np.empty(first.size)
    noisy = 0
    for index, (dx12, dx23) in enumerate(zip(first, second)):
        with warnings.catch_warnings(record=True) as caught:  # one summary below, not one per pair
            warnings.simplefilter("always", NumericalWarning)
            error, probability = aliasing_errors(dx12, dx23, dp_values, noise, dp_min=dp_min, dp_max=dp_max,
                                                 z=z, rule=rule)
        noisy += bool(caught)
        worst[index], mean[index], wrong[index] = error.max(), error.mean(), probability.max()
        if progress is not None:
            progress(index + 1, first.size)
    if noisy:
        warn_numerical(f"for {noisy} of {first.size} spacing pairs the phase noise at the smallest pitches "
                       "exceeds half the step between candidates, so their errors there are those of "
                       "noise-dominated phases")
    keys = (mean, worst) if rank_by == "worst" else (worst, mean)  # np.lexsort: last key is primary
    order = np.lexsort(keys)
    return SpacingRanking(dx12=first[order], dx23=second[order], worst_error=worst[order],
                          mean_error=mean[order], worst_wrong_probability=wrong[order],
                          dp_values=dp_values, snr_db=float(snr_db), perturb=perturb,
                          snr_reference=snr_reference, rank_by=rank_by)
