"""The analog block value object: :class:`AnalogBlock` (ZPK in rad/s, real gain).

Frequency and group-delay responses, corners and -3 dB frequencies,
discretization (:func:`circuitlab.dsp.discretize.discretize`) and method
comparison, and its export (dict, summary, CSV, plot).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from circuitlab.analysis.results_export import dataframe, exact_csv_text, write_csv
from circuitlab.data_classes import dataclass
from circuitlab.halfpower import HALF_POWER_DB, db, half_power_points, reference_gain, refine_peak
from circuitlab.dsp.discretize import (
    METHODS,
    DiscreteFilter,
    MethodComparison,
    analog_frequency_response,
    analog_group_delay,
    compare_methods,
    discretize,
)

__all__ = ["AnalogBlock"]


def _readonly(values: ArrayLike, dtype: Any = complex) -> NDArray[Any]:
    array = np.array(values, dtype=dtype).reshape(-1)
    array.setflags(write=False)
    return array


def _format_hz(value: float) -> str:
    """``1.061 kHz``: the engineering format the checks, figures and reports use (4 digits)."""
    from circuitlab.values import format_engineering

    return format_engineering(value, "Hz", digits=4)


@dataclass(frozen=True, eq=False)
class AnalogBlock:
    """Analog transfer function of a block of a circuit, in ZPK form.

    ``H(s) = gain * prod(s - zeros) / prod(s - poles)`` with roots in rad/s.

    Attributes
    ----------
    zeros, poles
        Read-only complex arrays (rad/s).
    gain
        Real gain.
    node, reference
        Output ``V(node) - V(reference)``.
    input_node
        Denominator node of a "between two nodes" block (``None``: the
        transfer is from the excitation itself).
    source
        Independent source that excites the block (``None``: the netlist's AC sources).
    title
        Title of the netlist it came from.
    notes
        How it was obtained (cancelled pairs, linearization, independence of diodes).
    """

    zeros: NDArray[np.complex128]
    poles: NDArray[np.complex128]
    gain: float
    node: str = "out"
    reference: str | None = None
    input_node: str | None = None
    source: str | None = None
    title: str = ""
    notes: tuple[str, ...] = ()

    @classmethod
    def from_zpk(cls, zeros: ArrayLike, poles: ArrayLike, gain: float, **labels: Any) -> AnalogBlock:
        """A block from a given analog ZPK (rad/s); ``labels`` fill the other fields."""
        return cls(zeros=_readonly(zeros), poles=_readonly(poles), gain=float(gain), **labels)

    @property
    def zpk(self) -> tuple[NDArray[np.complex128], NDArray[np.complex128], float]:
        """``(zeros, poles, gain)``."""
        return self.zeros, self.poles, self.gain

    @property
    def label(self) -> str:
        """``V(node)/V(input_node)``, ``V(node)/V1`` or ``V(node)``."""
        out = f"V({self.node}{', ' + self.reference if self.reference else ''})"
        if self.input_node is not None:
            return f"{out}/V({self.input_node})"
        if self.source is not None:
            return f"{out}/{self.source}"
        return out

    def corners_hz(self) -> tuple[float, ...]:
        """Distinct corner frequencies ``|root| / 2 pi`` of the non-zero poles and zeros (Hz), ascending."""
        roots = np.concatenate([self.poles, self.zeros])
        values = sorted({round(float(abs(r)) / (2 * math.pi), 9) for r in roots if abs(r) > 0})
        return tuple(values)

    def pole_sections(self) -> tuple[dict[str, float], ...]:
        """Poles as sections: ``{"f_hz", "zeta"}`` per real pole or complex pair (ascending)."""
        sections = []
        for pole in self.poles:
            if pole.imag < 0:
                continue
            magnitude = abs(pole)
            if magnitude == 0:
                sections.append({"f_hz": 0.0, "zeta": math.nan})
                continue
            sections.append({"f_hz": magnitude / (2 * math.pi), "zeta": float(-pole.real / magnitude)})
        return tuple(sorted(sections, key=lambda s: s["f_hz"]))

    def frequency_response(self, freqs: ArrayLike) -> NDArray[np.complex128]:
        """Complex response at ``freqs`` (Hz, any shape)."""
        return analog_frequency_response(self.zeros, self.poles, self.gain, freqs)

    def group_delay(self, freqs: ArrayLike) -> NDArray[np.float64]:
        """Group delay in seconds at ``freqs`` (Hz)."""
        return analog_group_delay(self.zeros, self.poles, freqs)

    def passband_gain(self) -> float:
        """Largest ``|H|`` over the corners (a fine log grid, refined on the exact response), or at infinity."""
        grid = self._grid()
        magnitude = db(self.frequency_response(grid))[None]
        peak = float(10 ** (refine_peak(lambda f: db(self.frequency_response(f)), grid, magnitude)[0][0] / 20))
        # a proper block whose degrees match (a high-pass) tends to |gain| above the grid
        return max(peak, abs(self.gain)) if self.zeros.size == self.poles.size else peak

    def minus_3db_frequencies(self, *, level_db: float = -HALF_POWER_DB) -> tuple[float, ...]:
        """Frequencies (Hz) where ``|H|`` crosses ``level_db`` below the reference gain.

        The −3 dB corner of :mod:`circuitlab.halfpower`: the reference is the DC
        gain when the block passes DC, else :meth:`passband_gain`; the crossings
        are refined on the exact ZPK response.
        """
        grid = self._grid()
        with np.errstate(divide="ignore", invalid="ignore"):
            dc_db = float(db(self.frequency_response(np.zeros(1)))[0])
        passband_db = 20 * math.log10(self.passband_gain())
        reference, _use_dc = reference_gain(dc_db, passband_db)
        points = half_power_points(grid, db(self.frequency_response(grid)),
                                   magnitude_at=lambda f: db(self.frequency_response(f)),
                                   reference_db=float(reference) + HALF_POWER_DB + level_db)
        return tuple(float(f) for f in points.frequencies)

    def _grid(self) -> NDArray[np.float64]:
        corners = self.corners_hz() or (1.0,)
        return np.geomspace(min(corners) * 1e-3, max(corners) * 1e3, 4000)

    def discretize(
        self,
        fs: float,
        *,
        method: str,
        prewarp: float | None = None,
        gain_frequency: float | None = None,
        matched_delay: bool | None = None,
        discontinuity_correction: bool | None = None,
        check: bool = True,
    ) -> DiscreteFilter:
        """Discrete-time equivalent at ``fs`` (see :func:`circuitlab.dsp.discretize.discretize`)."""
        return discretize(
            self.zeros, self.poles, self.gain, fs, method=method, prewarp=prewarp,  # type: ignore[arg-type]
            gain_frequency=gain_frequency, matched_delay=matched_delay,
            discontinuity_correction=discontinuity_correction, check=check,
        )

    def compare_methods(
        self,
        fs: float,
        *,
        band: tuple[float, float] | None = None,
        methods: Sequence[str] = METHODS,
        prewarp: float | None = None,
        n: int = 400,
        check: bool = True,
    ) -> MethodComparison:
        """All methods at ``fs`` with error reports over ``band`` (default 1 Hz .. 0.45 fs)."""
        band = (1.0, 0.45 * float(fs)) if band is None else band
        return compare_methods(self.zeros, self.poles, self.gain, fs, band=band, methods=methods,
                               prewarp=prewarp, n=n, check=check)

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form: ``zeros``/``poles`` as ``[re, im]`` lists (rad/s), ``gain``, labels, corners."""
        return {
            "zeros": [[float(r.real), float(r.imag)] for r in self.zeros],
            "poles": [[float(r.real), float(r.imag)] for r in self.poles],
            "gain": float(self.gain),
            "node": self.node,
            "reference": self.reference,
            "input_node": self.input_node,
            "source": self.source,
            "corners_hz": list(self.corners_hz()),
            "notes": list(self.notes),
        }

    def summary(self) -> str:
        """Multi-line description: label, roots, corners."""
        lines = [f"analog block {self.label}" + (f" of '{self.title}'" if self.title else "")
                 + f": {self.zeros.size} zeros, {self.poles.size} poles, gain {self.gain:.9g}"]
        lines.append("  zeros (rad/s): " + (", ".join(f"{r:.6g}" for r in self.zeros) or "none"))
        lines.append("  poles (rad/s): " + (", ".join(f"{r:.6g}" for r in self.poles) or "none"))
        parts = []
        for section in self.pole_sections():
            if section["f_hz"] == 0:
                parts.append("0 Hz (integrator)")
            elif section["zeta"] < 1 - 1e-9:
                parts.append(f"{_format_hz(section['f_hz'])} (pair, zeta {section['zeta']:.3g})")
            else:
                parts.append(_format_hz(section["f_hz"]))
        lines.append("  pole corners: " + (", ".join(parts) or "none"))
        lines.extend(f"  note: {note}" for note in self.notes)
        return "\n".join(lines)

    def _columns(self, freqs: ArrayLike | None) -> dict[str, Any]:
        f = self._grid()[::10] if freqs is None else np.asarray(freqs, dtype=float)
        response = self.frequency_response(f)
        with np.errstate(divide="ignore"):
            magnitude = 20 * np.log10(np.abs(response))
        return {"freq_hz": f, "mag_db": magnitude, "phase_deg": np.degrees(np.unwrap(np.angle(response)))}

    def to_csv(self, path: str | Path | None = None, *, freqs: ArrayLike | None = None,
               inputs: Sequence[str | Path] = ()) -> str:
        """CSV ``freq_hz,mag_db,phase_deg`` of the analog response (exact); atomic, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns(freqs)), path, inputs)

    def to_dataframe(self, *, freqs: ArrayLike | None = None) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns(freqs))

    def plot(self, *, freqs: ArrayLike | None = None, **options: Any) -> Any:
        """Bode plot of the analog response (:func:`circuitlab.figures.bode_figure`, ``options`` passed on)."""
        from circuitlab.figures import bode_figure

        f = self._grid()[::4] if freqs is None else np.asarray(freqs, dtype=float)
        options.setdefault("title", f"analog block {self.label}")
        return bode_figure(f, self.frequency_response(f), label=self.label, **options)
