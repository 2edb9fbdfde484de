"""The result of an AC analysis: a frequency response and what can be read from it.

:class:`AcResult` comes from :func:`circuitlab.analysis.ac.ac_analysis` (built-in engine,
which attaches an :class:`AcSolver` for exact evaluations) and from
:func:`circuitlab.analysis.ngspice.ngspice_ac` (no solver: grid values only).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import field
from functools import cached_property
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from circuitlab.analysis.results_export import csv_text, dataframe, plain, write_csv
from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError, warn_numerical
from circuitlab.halfpower import HalfPowerPoints, db, half_power_points, refine_peak

__all__ = ["AcResult", "AcSolver"]


class AcSolver(Protocol):
    """The small-signal equations behind an :class:`AcResult` (see :mod:`circuitlab.analysis.ac`)."""

    def evaluate(self, frequencies: np.ndarray) -> np.ndarray:
        """The exact response at ``frequencies`` (Hz), shape ``batch + (n,)``."""

    def derivative(self) -> np.ndarray:
        """``dH/ds`` on the result's frequency grid."""

    def zpk(self) -> tuple[np.ndarray, np.ndarray, float]:
        """Zeros, poles (rad/s) and gain."""


@dataclass(frozen=True)
class AcResult:
    """Frequency response ``V(node) - V(reference)`` of the AC sources.

    Axis convention: batch axes (Monte Carlo samples) first, frequency last.

    Attributes
    ----------
    frequency
        Frequencies in Hz, shape ``(n_freq,)``.
    response
        Complex response, shape ``batch + (n_freq,)``.
    node, reference
        The output node and optional reference node.
    source
        The exciting source (``None``: all AC sources of the netlist).
    title
        Title of the circuit it came from.
    metadata
        Plain data about the run: ``engine``, ``notes``, ``linearization``.
    solver
        The circuit's small-signal equations (:class:`AcSolver`), which give the
        exact response at any frequency, its derivative and the poles and zeros;
        ``None`` for a result read from ngspice.
    """

    frequency: np.ndarray
    response: np.ndarray
    node: str
    reference: str | None = None
    source: str | None = None
    title: str = ""
    metadata: Mapping[str, Any] = field(default_factory=dict)
    solver: AcSolver | None = field(default=None, repr=False, compare=False)

    @property
    def omega(self) -> np.ndarray:
        """Angular frequency (rad/s)."""
        return 2 * np.pi * self.frequency

    @property
    def magnitude(self) -> np.ndarray:
        """|H| (V/V)."""
        return np.abs(self.response)

    @property
    def magnitude_db(self) -> np.ndarray:
        """20·log10|H| in dB."""
        with np.errstate(divide="ignore"):
            return 20 * np.log10(np.abs(self.response))

    def phase_deg(self, *, unwrap: bool = False) -> np.ndarray:
        """Phase in degrees, optionally unwrapped along frequency."""
        phase = np.angle(self.response)
        if unwrap:
            phase = np.unwrap(phase, axis=-1)
        return np.degrees(phase)

    @property
    def group_delay(self) -> np.ndarray:
        """Group delay ``tau = -Re(H'(s) / H(s))`` at ``s = j omega``, in seconds (``nan`` where H = 0).

        Exact at every grid point (docs/ac.md, "Group delay"); without the circuit's matrices
        (the ngspice engine) centred finite differences of the unwrapped phase.
        """
        derivative = self.derivative
        if derivative is None:
            phase = np.unwrap(np.angle(self.response), axis=-1)
            return -np.gradient(phase, self.omega, axis=-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = derivative / self.response
        return np.where(self.response != 0, -ratio.real, np.nan)

    @cached_property
    def derivative(self) -> np.ndarray | None:
        """``dH/ds`` at ``s = j 2 pi f`` (one more stacked solve, kept); ``None`` without matrices (ngspice)."""
        return None if self.solver is None else self.solver.derivative()

    def evaluate(self, frequencies: Any) -> np.ndarray:
        """The exact response at ``frequencies`` (Hz, 0 included); AnalysisError without matrices (ngspice)."""
        return self._solver("evaluate()").evaluate(np.asarray(frequencies, dtype=float))

    def _solver(self, what: str) -> AcSolver:
        if self.solver is None:
            engine = self.metadata.get("engine", "ngspice")
            raise AnalysisError(f"{what} is not available from {engine}: its result carries samples, "
                                "not the circuit's equations; use engine=\"builtin\"")
        return self.solver

    def crossings(self, level_db: float) -> np.ndarray:
        """Frequencies where the magnitude crosses ``level_db`` (log-interpolated), single response."""
        if self.response.ndim != 1:
            raise AnalysisError("crossings() needs a single response; index the batch first")
        magnitude = self.magnitude_db - level_db
        log_f = np.log10(self.frequency)
        found = []
        for k in np.nonzero(np.diff(np.signbit(magnitude)))[0]:
            m0, m1 = magnitude[k], magnitude[k + 1]
            t = m0 / (m0 - m1) if m0 != m1 else 0.0
            found.append(10 ** (log_f[k] + t * (log_f[k + 1] - log_f[k])))
        return np.array(found)

    def half_power_points(self, *, reference_db: float | None = None,
                          band: tuple[float, float] | None = None,
                          passband_db: float | None = None) -> HalfPowerPoints:
        """−3 dB points with their reference level (definition: :mod:`circuitlab.halfpower`).

        The level is 3.0103 dB below the DC gain when the circuit passes DC, else
        below the pass-band gain: ``passband_db`` if given (e.g. the peak with ideal
        op-amps), otherwise the peak over ``band`` (default the whole grid).  The
        crossings are bracketed by the grid and refined on the exact response, so
        they do not depend on the grid density.

        Examples
        --------
        >>> from circuitlab.analysis.ac import ac_analysis
        >>> from circuitlab.netlist.circuit import Circuit
        >>> rc = Circuit.from_spice("rc\\nV1 in 0 ac 1\\nR1 in out 32k\\nC1 out 0 1u\\n")
        >>> points = ac_analysis(rc, node="out").half_power_points()
        >>> points.reference, round(float(points.frequencies[0]), 5)  # 1/(2 pi R C)
        ('dc', 4.97359)
        """
        if self.response.ndim != 1:
            raise AnalysisError("half_power_points() needs a single response; index the batch first")
        evaluate = None if self.solver is None else self.solver.evaluate
        magnitude_at = None if evaluate is None else (lambda f: db(evaluate(f)))
        dc_db = math.nan
        if evaluate is not None and reference_db is None:
            try:
                dc_db = float(db(evaluate(np.zeros(1)))[0])
            except AnalysisError:  # no DC solution (a node held only by capacitors): no DC gain
                dc_db = -math.inf
        elif reference_db is None:
            warn_numerical(f"V({self.node}): no exact response (an ngspice result), so the DC gain is "
                           "unknown and the -3 dB points are interpolated on the grid below its peak")
        if passband_db is None and reference_db is None:
            passband_db = self.passband_db(band=band)
        return half_power_points(self.frequency, self.magnitude_db, magnitude_at=magnitude_at,
                                 dc_db=dc_db, passband_db=passband_db, reference_db=reference_db,
                                 passband="passband")

    def passband_db(self, *, band: tuple[float, float] | None = None) -> float:
        """Peak gain (dB) over ``band`` (default the grid), refined between grid points on the exact response."""
        if self.response.ndim != 1:
            raise AnalysisError("passband_db() needs a single response; index the batch first")
        inside = np.ones(self.frequency.size, dtype=bool) if band is None else (
            (self.frequency >= band[0]) & (self.frequency <= band[1]))
        if not inside.any():
            raise AnalysisError(f"no grid frequency inside the band {band[0]:g}-{band[1]:g} Hz")
        grid, magnitude = self.frequency[inside], self.magnitude_db[inside]
        evaluate = None if self.solver is None else self.solver.evaluate
        peak_at = (lambda f: db(evaluate(f))) if evaluate is not None else (
            lambda f: np.interp(np.log10(f), np.log10(grid), magnitude))
        return float(refine_peak(peak_at, grid, magnitude[None])[0][0])

    def minus_3db_points(self, *, reference_db: float | None = None,
                         band: tuple[float, float] | None = None) -> np.ndarray:
        """−3 dB frequencies (Hz): :meth:`half_power_points` without the reference level."""
        return self.half_power_points(reference_db=reference_db, band=band).frequencies

    def at(self, frequency: float) -> complex | np.ndarray:
        """Response at ``frequency`` (log-frequency interpolation of magnitude and phase)."""
        log_f = np.log10(self.frequency)
        x = np.log10(frequency)
        magnitude = np.interp(x, log_f, self.magnitude_db) if self.response.ndim == 1 else np.array(
            [np.interp(x, log_f, row) for row in self.magnitude_db.reshape(-1, log_f.size)])
        phase = self.phase_deg(unwrap=True)
        phase = np.interp(x, log_f, phase) if self.response.ndim == 1 else np.array(
            [np.interp(x, log_f, row) for row in phase.reshape(-1, log_f.size)])
        return 10 ** (magnitude / 20) * np.exp(1j * np.radians(phase))

    # ---------------------------------------------------------------- export
    def _columns(self, unwrap: bool = False) -> dict[str, np.ndarray]:
        if self.response.ndim != 1:
            raise AnalysisError("a table of the response needs a single response; index the batch first")
        return {"freq_hz": self.frequency, "mag_db": self.magnitude_db,
                "phase_deg": self.phase_deg(unwrap=unwrap)}

    def to_csv(self, path: str | Path | None = None, *, unwrap: bool = False,
               inputs: Sequence[str | Path] = ()) -> str:
        """CSV ``freq_hz,mag_db,phase_deg``, written atomically to ``path`` (never over ``inputs``)."""
        return write_csv(csv_text(self._columns(unwrap)), path, inputs)

    def to_dataframe(self, *, unwrap: bool = False) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns(unwrap))

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able data: ``frequency_hz``, ``response`` (``re``/``im`` lists), names, metadata."""
        return {"node": self.node, "reference": self.reference, "source": self.source, "title": self.title,
                "frequency_hz": plain(self.frequency), "response": plain(self.response),
                "metadata": plain({k: v for k, v in self.metadata.items() if k != "linearization"})}

    def to_control(self):
        """The exact rational transfer function as a ``control.TransferFunction``.

        From the circuit's poles and zeros (:meth:`zpk`), not fitted to the sampled response;
        devices linearized at the operating point, as for :attr:`response`.
        """
        import control

        zeros, poles, gain = self.zpk()
        numerator = np.real_if_close(gain * np.poly(zeros)) if len(zeros) else np.array([gain])
        denominator = np.real_if_close(np.poly(poles))
        return control.TransferFunction(np.real(numerator), np.real(denominator))

    def zpk(self) -> tuple[np.ndarray, np.ndarray, float]:
        """Zeros, poles (rad/s) and gain of :attr:`response`'s transfer function (one sample of a batch)."""
        return self._solver("zpk()").zpk()

    def plot(self, **options: Any) -> Any:
        """Bode plot: :func:`circuitlab.figures.bode_figure` of this response (options passed on).

        Returns
        -------
        matplotlib.figure.Figure
        """
        from circuitlab.figures import bode_figure

        if self.response.ndim != 1:
            raise AnalysisError("plot() needs a single response; index the batch first")
        options.setdefault("title", self.title or f"V({self.node})")
        return bode_figure(self.frequency, self.response, **options)
