"""Sample-by-sample model of the slip stage's rectifier and RC envelope (thesis §4.4.2).

A source ``v_in[n]`` drives a diode (Shockley with RS, an ideal drop, or a precision rectifier)
into ``R6 || C6``: ``C dv/dt = I_d(v_in - v) - v / R``.  Signals are ``(n_samples,)`` or
``(n_channels, n_samples)``; passing :attr:`EnvelopeResult.final_state` on gives the batch result
chunk by chunk.  The models, the integration and the validity limits: docs/dsp_design.md,
"circuitlab.dsp.envelope".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from circuitlab.analysis.results_export import dataframe, exact_csv_text, json_safe, write_csv
from circuitlab.constants import BOLTZMANN, ELEMENTARY_CHARGE
from circuitlab.data_classes import dataclass
from circuitlab.models.diodes import DiodeLaw as DiodeModel  # the one diode law (models.diodes)
from circuitlab.errors import ConvergenceError, SpecificationError

import circuitlab.analysis.jit_cache  # noqa: F401  (first: numba's cache goes to the user cache folder)

try:  # numba is a project dependency; the fallback only keeps imports working
    from numba import njit
except ImportError:  # pragma: no cover
    def njit(*args: Any, **kwargs: Any) -> Any:  # type: ignore[misc]
        if args and callable(args[0]):
            return args[0]
        return lambda function: function

__all__ = [
    "DiodeModel",
    "EnvelopeDetector",
    "EnvelopeState",
    "EnvelopeResult",
    "BOLTZMANN",
    "ELEMENTARY_CHARGE",
]



@dataclass(frozen=True, eq=False)
class EnvelopeState:
    """State of the envelope detector between chunks (one value per channel).

    Attributes
    ----------
    capacitor_voltage
        Envelope voltage ``v`` (V).
    junction_voltage
        Diode junction voltage (V; ``"diode"`` rectifier).
    net_current
        ``I_d - v / R`` at the last sample (A; trapezoidal rule).
    """

    capacitor_voltage: NDArray[np.float64]
    junction_voltage: NDArray[np.float64]
    net_current: NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class EnvelopeResult:
    """Envelope of one or more channels.

    Attributes
    ----------
    output
        Capacitor voltage, ``(n_channels, n_samples)``.
    fs
        Sampling rate of the simulation (Hz).
    final_state
        State after the last sample (for streaming).
    detector
        The :class:`EnvelopeDetector` used.
    max_newton_iterations
        Largest number of Newton iterations in any sample (``"diode"``).
    """

    output: NDArray[np.float64]
    fs: float
    final_state: EnvelopeState
    detector: EnvelopeDetector
    max_newton_iterations: int = 0

    @property
    def time(self) -> NDArray[np.float64]:
        """Sample times in s from the first sample."""
        return np.arange(self.output.shape[1]) / self.fs

    def sampled(self, fs: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Envelope sampled at a lower rate ``fs`` (an integer divisor of the simulation rate).

        Returns
        -------
        (time, values)
            ``values`` has shape ``(n_channels, n)``.
        """
        ratio = self.fs / float(fs)
        factor = int(round(ratio))
        if factor < 1 or abs(ratio - factor) > 1e-9 * ratio:
            raise SpecificationError(
                f"sampling rate {fs:g} Hz must divide the simulation rate {self.fs:g} Hz"
            )
        return self.time[::factor], self.output[:, ::factor]

    def _columns(self) -> dict[str, Any]:
        columns: dict[str, Any] = {"time_s": self.time}
        columns.update({f"ch{i + 1}": row for i, row in enumerate(self.output)})
        return columns

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary: ``fs``, ``time_s``, ``envelope`` per channel, the detector's R, C and rectifier."""
        return json_safe({"fs": self.fs, "time_s": self.time, "envelope": self.output,
                          "resistance": self.detector.resistance, "capacitance": self.detector.capacitance,
                          "rectifier": self.detector.rectifier, "integration": self.detector.integration,
                          "max_newton_iterations": self.max_newton_iterations})

    def to_csv(self, path: str | Path | None = None, *, inputs: Sequence[str | Path] = ()) -> str:
        """CSV ``time_s,ch1,...`` (exact numbers); atomic when ``path`` is given, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def plot(self, ax: Any = None, *, channels: Any = None) -> Any:
        """Envelope of ``channels`` (default all, at most 8): :func:`~circuitlab.figures.transient_figure`."""
        from circuitlab.figures import transient_figure

        chosen = range(min(self.output.shape[0], 8)) if channels is None else np.atleast_1d(channels)
        return transient_figure(self.time, {f"ch{int(c) + 1}": self.output[int(c)] for c in chosen}, ax=ax,
                                title=f"{self.detector.rectifier} rectifier, "
                                      f"RC = {self.detector.time_constant * 1e3:.3g} ms")


# ---------------------------------------------------------------------------
# kernels
# ---------------------------------------------------------------------------


@njit(cache=True)
def _diode_kernel(vin, h, resistance, capacitance, i_s, nvt, r_s, trapezoidal, v_state, vj_state,
                  f_state, tolerance, max_iterations, out):  # pragma: no cover - compiled
    n_channels, n_samples = vin.shape
    worst = 0
    c_over_h = capacitance / h
    for c in range(n_channels):
        v = v_state[c]
        vj = vj_state[c]
        f_prev = f_state[c]
        for i in range(n_samples):
            x = vin[c, i]
            if trapezoidal:
                a = c_over_h + 0.5 / resistance
                beta = 0.5
                cst = c_over_h * v + 0.5 * f_prev
            else:
                a = c_over_h + 1.0 / resistance
                beta = 1.0
                cst = c_over_h * v
            # F(vj) = a (x - vj - RS Id) - beta Id - cst, strictly decreasing in vj
            lo = min(x - cst / a - 1e-3, -1e-3)
            id_hi = max((a * x - cst) / beta, 0.0) * (1.0 + 1e-9) + i_s
            hi = nvt * math.log1p(id_hi / i_s)
            if vj <= lo or vj >= hi:
                vj = 0.5 * (lo + hi) if hi - lo < 1.0 else min(max(vj, lo + 1e-6), hi - 1e-6)
            iterations = 0
            current = 0.0
            converged = False
            for iterations in range(1, max_iterations + 1):
                e = math.exp(vj / nvt)
                current = i_s * (e - 1.0)
                g = i_s * e / nvt
                residual = a * (x - vj - r_s * current) - beta * current - cst
                if residual > 0.0:
                    lo = vj
                else:
                    hi = vj
                # Newton in vj: the residual is concave in vj, so from the right of
                # the root (residual < 0) this step never overshoots.
                slope = -a * (1.0 + r_s * g) - beta * g
                new = vj - residual / slope
                if abs(new - vj) <= tolerance:
                    vj = new
                    converged = True
                    break
                if (new <= lo or new >= hi) and residual > 0.0 and e > 1e-280:
                    # From the left it may overshoot past the bracket: take the Newton
                    # step in the current instead (the residual is convex in Id, so
                    # that step stops short of the root).
                    slope_current = -a * (nvt / (i_s * e) + r_s) - beta
                    ratio = e - residual / (slope_current * i_s)
                    if ratio > 0.0:
                        new = vj + nvt * math.log(ratio / e)
                if new <= lo or new >= hi:
                    new = 0.5 * (lo + hi)
                step = abs(new - vj)
                vj = new
                if step <= tolerance or hi - lo <= tolerance:
                    converged = True
                    break
            if not converged:
                return -1 - c * n_samples - i
            if iterations > worst:
                worst = iterations
            current = i_s * math.expm1(vj / nvt)
            v = x - vj - r_s * current
            f_prev = current - v / resistance
            out[c, i] = v
        v_state[c] = v
        vj_state[c] = vj
        f_state[c] = f_prev
    return worst


@njit(cache=True)
def _ideal_kernel(vin, decay, drop, v_state, out):  # pragma: no cover - compiled
    n_channels, n_samples = vin.shape
    for c in range(n_channels):
        v = v_state[c]
        for i in range(n_samples):
            v = v * decay
            target = vin[c, i] - drop
            if target > v:
                v = target
            out[c, i] = v
        v_state[c] = v
    return 0


# ---------------------------------------------------------------------------
# detector
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class EnvelopeDetector:
    """Half-wave rectifier feeding ``R6 || C6`` (defaults of ``slip_tran.cir``).

    Attributes
    ----------
    resistance
        R6 in ohm (default 100 kΩ).
    capacitance
        C6 in F (default 100 nF, RC = 10 ms).
    rectifier
        ``"diode"`` (Shockley model), ``"ideal_drop"`` or ``"precision"``.
    diode
        Diode parameters (``"diode"`` only).
    forward_drop
        Constant drop in V (``"ideal_drop"`` only).
    integration
        ``"trapezoidal"`` (default) or ``"backward_euler"`` (``"diode"`` only).
    tolerance
        Newton convergence tolerance on the junction voltage (V).
    max_iterations
        Newton iteration limit per sample.
    """

    resistance: float = 100e3
    capacitance: float = 100e-9
    rectifier: Literal["diode", "ideal_drop", "precision"] = "diode"
    diode: DiodeModel = field(default_factory=DiodeModel)
    forward_drop: float = 0.6
    integration: Literal["trapezoidal", "backward_euler"] = "trapezoidal"
    tolerance: float = 1e-12
    max_iterations: int = 100

    def __post_init__(self) -> None:
        if not (self.resistance > 0 and self.capacitance > 0):
            raise SpecificationError("resistance and capacitance must be positive")
        if self.rectifier not in ("diode", "ideal_drop", "precision"):
            raise SpecificationError(
                f"unknown rectifier {self.rectifier!r}: use 'diode', 'ideal_drop' or 'precision'"
            )
        if self.integration not in ("trapezoidal", "backward_euler"):
            raise SpecificationError(
                f"unknown integration {self.integration!r}: use 'trapezoidal' or 'backward_euler'"
            )
        d = self.diode
        if not (d.saturation_current > 0 and d.emission_coefficient > 0 and d.series_resistance >= 0):
            raise SpecificationError("diode needs IS > 0, N > 0 and RS >= 0")

    @property
    def time_constant(self) -> float:
        """``R C`` in s."""
        return self.resistance * self.capacitance

    def rest_state(self, n_channels: int, *, voltage: float = 0.0) -> EnvelopeState:
        """Consistent state with the capacitor at ``voltage`` and zero input."""
        v = np.full(int(n_channels), float(voltage))
        if self.rectifier == "diode":
            current = self.diode.current(-v)
            junction = -v - self.diode.series_resistance * current
        else:
            current = np.zeros_like(v)
            junction = np.zeros_like(v)
        return EnvelopeState(capacitor_voltage=v, junction_voltage=np.asarray(junction, float),
                             net_current=np.asarray(current - v / self.resistance, float))

    def simulate(
        self,
        v_in: ArrayLike,
        fs: float,
        *,
        state: EnvelopeState | None = None,
        initial_voltage: float | None = None,
    ) -> EnvelopeResult:
        """Run the detector over ``v_in`` sampled at ``fs``.

        Parameters
        ----------
        v_in
            Input voltage, ``(n_samples,)`` or ``(n_channels, n_samples)``.
        fs
            Sampling rate in Hz (the integration step is ``1 / fs``).
        state
            State to continue from (e.g. the previous chunk's ``final_state``).
        initial_voltage
            Start at rest with the capacitor at this voltage (default 0 V).
            Give ``state`` or ``initial_voltage``, not both.

        Raises
        ------
        circuitlab.errors.ConvergenceError
            If Newton's method does not converge in a sample (not expected:
            the safeguarded iteration always converges for finite inputs).

        Examples
        --------
        >>> import numpy as np
        >>> result = EnvelopeDetector(rectifier="precision").simulate(np.array([0.0, 1.0, 0.0]), 1e3)
        >>> [round(float(v), 4) for v in result.output[0]]
        [0.0, 1.0, 0.9048]
        """
        data = np.asarray(v_in, dtype=float)
        if data.ndim == 1:
            data = data[None, :]
        if data.ndim != 2:
            raise SpecificationError(f"v_in must be 1-D or 2-D, got shape {data.shape}")
        if not np.all(np.isfinite(data)):
            raise SpecificationError("v_in contains NaN or infinite samples")
        fs = float(fs)
        if not fs > 0:
            raise SpecificationError(f"fs must be positive, got {fs}")
        n_channels = data.shape[0]
        if state is not None and initial_voltage is not None:
            raise SpecificationError("give state or initial_voltage, not both")
        if state is None:
            state = self.rest_state(n_channels, voltage=0.0 if initial_voltage is None else initial_voltage)
        if state.capacitor_voltage.shape != (n_channels,):
            raise SpecificationError(
                f"state has {state.capacitor_voltage.shape[0]} channels, input {n_channels}"
            )
        v = np.array(state.capacitor_voltage, dtype=float)
        vj = np.array(state.junction_voltage, dtype=float)
        f = np.array(state.net_current, dtype=float)
        out = np.empty_like(data)
        data = np.ascontiguousarray(data)
        h = 1.0 / fs
        worst = 0
        if self.rectifier == "diode":
            d = self.diode
            code = _diode_kernel(
                data, h, float(self.resistance), float(self.capacitance), float(d.saturation_current),
                float(d.slope_voltage), float(d.series_resistance), self.integration == "trapezoidal",
                v, vj, f, float(self.tolerance), int(self.max_iterations), out,
            )
            if code < 0:
                index = -1 - code
                raise ConvergenceError(
                    f"diode envelope: Newton did not converge in {self.max_iterations} iterations at "
                    f"channel {index // data.shape[1] + 1}, sample {index % data.shape[1]}"
                )
            worst = int(code)
        else:
            drop = float(self.forward_drop) if self.rectifier == "ideal_drop" else 0.0
            _ideal_kernel(data, math.exp(-h / self.time_constant), drop, v, out)
            f = -v / self.resistance
        out.setflags(write=False)
        final = EnvelopeState(capacitor_voltage=v, junction_voltage=vj, net_current=f)
        return EnvelopeResult(output=out, fs=fs, final_state=final, detector=self,
                              max_newton_iterations=worst)
