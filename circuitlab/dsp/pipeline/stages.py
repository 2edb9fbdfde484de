"""The per-channel stages of the slip pipeline and their immutable states.

Each stage (:class:`SosFilterStage`, :class:`RectifierStage`,
:class:`RmsEnvelopeStage`, :class:`DecisionStage`, :class:`ChannelLogicStage`)
has ``initial_state`` and ``process(x, state) -> (y, new_state)``; the states
(:class:`FilterState`, :class:`WindowState`, :class:`DecisionState`,
:class:`SlipState`) are frozen.  See :mod:`circuitlab.dsp.pipeline` for the
conventions.
"""

from __future__ import annotations

import numpy as np

from circuitlab.data_classes import dataclass
from circuitlab.dsp import _kernels as kernels
from circuitlab.dsp.pipeline._common import _as_signal, _frozen, _power_code
from circuitlab.dsp.pipeline.config import DecisionMode, FilterInitial, RectifyMode

__all__ = [
    "FilterState",
    "WindowState",
    "DecisionState",
    "SlipState",
    "SosFilterStage",
    "RectifierStage",
    "RmsEnvelopeStage",
    "DecisionStage",
    "ChannelLogicStage",
]


# --------------------------------------------------------------------------- states
@dataclass(frozen=True)
class FilterState:
    """State of the SOS filter of every channel.

    Attributes
    ----------
    zi
        Transposed-direct-form-II state, shape ``(n_channels, n_sections, 2)``.
    started
        Per channel, 1 once a sample has been filtered (0: the steady-state
        initialisation is still pending).
    """

    zi: np.ndarray
    started: np.ndarray

    @classmethod
    def initial(cls, n_channels: int, n_sections: int) -> "FilterState":
        """Rest state for ``n_channels`` channels."""
        return cls(
            _frozen(np.zeros((n_channels, n_sections, 2))),
            _frozen(np.zeros(n_channels, dtype=np.int64)),
        )

    def mutable(self) -> tuple[np.ndarray, np.ndarray]:
        """Writable copies of the arrays."""
        return self.zi.copy(), self.started.copy()


@dataclass(frozen=True)
class WindowState:
    """State of a causal sliding-window sum over ``h`` samples.

    Attributes
    ----------
    count
        Samples consumed so far (the block position is ``count % h``).
    prefix
        Running sum since the start of the current block, shape ``(n_channels,)``.
    suffix
        Suffix sums of the previous block, shape ``(n_channels, h)``.
    buffer
        Values of the current block, shape ``(n_channels, h)``.
    """

    count: int
    prefix: np.ndarray
    suffix: np.ndarray
    buffer: np.ndarray

    @classmethod
    def initial(cls, n_channels: int, h: int) -> "WindowState":
        """Zero history."""
        return cls(
            0,
            _frozen(np.zeros(n_channels)),
            _frozen(np.zeros((n_channels, h))),
            _frozen(np.zeros((n_channels, h))),
        )

    @property
    def window(self) -> int:
        """The window length ``h``."""
        return int(self.suffix.shape[1])

    def mutable(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Writable copies of the arrays."""
        return self.prefix.copy(), self.suffix.copy(), self.buffer.copy()


@dataclass(frozen=True)
class DecisionState:
    """State of the ON/OFF decision.

    Attributes
    ----------
    window
        Window-sum state of the envelope (``"mean"`` decision).
    run_length
        Per channel, consecutive samples above threshold, capped at ``h_d``
        (``"all"`` decision).
    """

    window: WindowState
    run_length: np.ndarray

    @classmethod
    def initial(cls, n_channels: int, h: int, mode: DecisionMode) -> "DecisionState":
        """Zero history."""
        size = h if mode in ("mean", "whole-window") else 1
        return cls(
            WindowState.initial(n_channels, size), _frozen(np.zeros(n_channels, dtype=np.int64))
        )


@dataclass(frozen=True)
class SlipState:
    """Complete state of a :class:`SlipPipeline` between two chunks.

    Attributes
    ----------
    count
        Samples processed so far (index of the next sample).
    filter
        :class:`FilterState`.
    envelope
        :class:`WindowState` of the RMS envelope.
    decision
        :class:`DecisionState`.
    """

    count: int
    filter: FilterState
    envelope: WindowState
    decision: DecisionState

    @property
    def n_channels(self) -> int:
        """Number of channels."""
        return int(self.filter.zi.shape[0])


# --------------------------------------------------------------------------- stages
@dataclass(frozen=True)
class SosFilterStage:
    """SOS filter of every channel (``scipy.signal.sosfilt`` with explicit state).

    Parameters
    ----------
    sos
        Array of shape ``(n_sections, 6)``.
    initial
        ``"steady"`` (step steady state from the first sample) or ``"zero"``.
    """

    sos: np.ndarray
    initial: FilterInitial = "steady"

    def initial_state(self, n_channels: int) -> FilterState:
        """Rest state; see :class:`FilterState`."""
        return FilterState.initial(n_channels, self.sos.shape[0])

    def process(self, x: np.ndarray, state: FilterState) -> tuple[np.ndarray, FilterState]:
        """Filter ``x`` (shape ``(n_channels, n)``) from ``state``.

        Returns
        -------
        y : numpy.ndarray
            Filtered signal, same shape as ``x``.
        state : FilterState
            State after the last sample.
        """
        from scipy.signal import sosfilt, sosfilt_zi

        x = _as_signal(x, n_channels=state.zi.shape[0])
        zi, started = state.mutable()
        if x.shape[1] == 0:
            return x.copy(), state
        pending = started == 0
        if pending.any():
            if self.initial == "steady":
                unit = sosfilt_zi(np.array(self.sos, dtype=np.float64))
                zi[pending] = unit[None, :, :] * x[pending, 0][:, None, None]
            started[pending] = 1
        sos = np.array(self.sos, dtype=np.float64)  # scipy needs a writable array
        y, zf = sosfilt(sos, x, axis=1, zi=np.ascontiguousarray(zi.transpose(1, 0, 2)))
        new_zi = np.ascontiguousarray(zf.transpose(1, 0, 2))
        return y, FilterState(_frozen(new_zi), _frozen(started))


@dataclass(frozen=True)
class RectifierStage:
    """Half- or full-wave rectification followed by a power ``p`` (stateless).

    Parameters
    ----------
    mode
        ``"full"`` or ``"half"``.
    power
        Exponent ``p > 0``; 1, 2 and 3 are computed by multiplication.
    """

    mode: RectifyMode = "full"
    power: float = 1.0

    def initial_state(self, n_channels: int) -> None:
        """The stage has no state."""
        return None

    def process(self, x: np.ndarray, state: None = None) -> tuple[np.ndarray, None]:
        """Rectify and raise to ``power``; returns ``(r, None)``."""
        x = _as_signal(x)
        r = np.maximum(x, 0.0) if self.mode == "half" else np.abs(x)
        code = _power_code(self.power)
        if code == 1:
            return r, None
        if code == 2:
            return r * r, None
        if code == 3:
            return r * r * r, None
        return r**self.power, None


@dataclass(frozen=True)
class RmsEnvelopeStage:
    """Causal sliding RMS over ``window`` samples with zero history.

    ``e[n] = (sqrt((r[n-h+1]**2 + ... + r[n]**2) / divisor)) ** root`` with
    ``r[k] = 0`` for ``k < 0``.  O(1) per sample, no subtraction (see
    :mod:`circuitlab.dsp._kernels`), hence no drift over arbitrarily long recordings.

    Parameters
    ----------
    window
        Samples in the window.
    divisor
        Divisor of the window sum (default ``window``: a true RMS; eq. 4.7
        read literally divides by ``W = window - 1``).
    root
        Exponent applied to the RMS (1; ``1 / p`` expresses the envelope of
        ``|y|**p`` in volts).
    """

    window: int
    divisor: float | None = None
    root: float = 1.0

    def initial_state(self, n_channels: int) -> WindowState:
        """Zero history."""
        return WindowState.initial(n_channels, self.window)

    def process(self, x: np.ndarray, state: WindowState) -> tuple[np.ndarray, WindowState]:
        """Envelope of ``x`` (shape ``(n_channels, n)``); returns ``(e, new_state)``."""
        x = _as_signal(x, n_channels=state.prefix.shape[0])
        prefix, suffix, buffer = state.mutable()
        sums = np.empty_like(x)
        kernels.window_sum_kernel(x * x, self.window, state.count % self.window, prefix, suffix, buffer, sums)
        divisor = float(self.window if self.divisor is None else self.divisor)
        envelope = np.sqrt(sums * (1.0 / divisor))
        if self.root != 1.0:
            envelope = envelope**self.root
        new_state = WindowState(
            state.count + x.shape[1], _frozen(prefix), _frozen(suffix), _frozen(buffer)
        )
        return envelope, new_state


@dataclass(frozen=True)
class DecisionStage:
    """ON/OFF decision on the envelope.

    Parameters
    ----------
    window
        ``h_d`` in samples.
    threshold
        Threshold (>= 0).
    mode
        ``"mean"``: ON when ``mean(e[n-h_d+1..n]) > threshold`` (zero history);
        ``"all"``: ON when ``e[k] > threshold`` for every ``k`` in the window;
        ``"whole-window"``: ON when the ``"mean"`` condition holds at every one
        of the last ``h_d`` samples; ``"envelope"``: ON when ``e[n] > threshold``
        (use ``window=1``).
    """

    window: int
    threshold: float
    mode: DecisionMode = "mean"

    def initial_state(self, n_channels: int) -> DecisionState:
        """Zero history."""
        return DecisionState.initial(n_channels, self.window, self.mode)

    def process(self, envelope: np.ndarray, state: DecisionState) -> tuple[np.ndarray, DecisionState]:
        """Boolean decisions, same shape as ``envelope``; returns ``(d, new_state)``."""
        envelope = _as_signal(envelope, n_channels=state.run_length.shape[0])
        out = np.empty(envelope.shape, dtype=np.bool_)
        if self.mode in ("mean", "whole-window"):
            window = state.window
            prefix, suffix, buffer = window.mutable()
            sums = np.empty_like(envelope)
            kernels.window_sum_kernel(
                envelope, self.window, window.count % self.window, prefix, suffix, buffer, sums
            )
            np.greater(sums * (1.0 / self.window), self.threshold, out=out)
            new_window = WindowState(
                window.count + envelope.shape[1], _frozen(prefix), _frozen(suffix), _frozen(buffer)
            )
            if self.mode == "mean":
                return out, DecisionState(new_window, state.run_length)
            run = state.run_length.copy()
            kernels.run_length_kernel(out.astype(np.float64), 0.5, self.window, run, out)
            return out, DecisionState(new_window, _frozen(run))
        run = state.run_length.copy()
        window = 1 if self.mode == "envelope" else self.window
        kernels.run_length_kernel(envelope, self.threshold, window, run, out)
        return out, DecisionState(state.window, _frozen(run))


@dataclass(frozen=True)
class ChannelLogicStage:
    """AND within groups, OR across groups (stateless).

    Parameters
    ----------
    groups
        Groups of 1-based channel numbers; None means OR of all channels.
    """

    groups: tuple[tuple[int, ...], ...] | None = None

    def initial_state(self, n_channels: int) -> None:
        """The stage has no state."""
        return None

    def group_decisions(self, decisions: np.ndarray) -> np.ndarray:
        """AND of every group, shape ``(n_groups, n)``."""
        decisions = np.asarray(decisions, dtype=np.bool_)
        if self.groups is None:
            return decisions.copy()
        return np.stack(
            [np.logical_and.reduce(decisions[[c - 1 for c in group]], axis=0) for group in self.groups]
        )

    def process(self, decisions: np.ndarray, state: None = None) -> tuple[np.ndarray, None]:
        """Final decision, shape ``(n,)``; returns ``(d, None)``."""
        return np.logical_or.reduce(self.group_decisions(decisions), axis=0), None
