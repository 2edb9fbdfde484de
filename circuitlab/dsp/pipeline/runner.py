"""The composed slip pipeline: :class:`SlipPipeline`, :class:`SlipStreamer` and :func:`run_batch`.

:class:`SlipPipeline` processes chunks with explicit state (a fused compiled
kernel or the stages one after the other); :class:`SlipStreamer` is the
allocation-free one-sample-at-a-time path.  See :mod:`circuitlab.dsp.pipeline`
for the stages and conventions.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any, Literal

import numpy as np

from circuitlab.dsp import _kernels as kernels
from circuitlab.dsp.pipeline._common import (
    _as_signal,
    _check_finite,
    _frozen,
    _power_code,
    _raise_blown_up,
    _readonly_view,
)
from circuitlab.dsp.pipeline.config import SlipConfig, _group_matrix
from circuitlab.dsp.pipeline.detection import SlipDetection
from circuitlab.dsp.pipeline.stages import (
    ChannelLogicStage,
    DecisionStage,
    DecisionState,
    FilterState,
    RectifierStage,
    RmsEnvelopeStage,
    SlipState,
    SosFilterStage,
    WindowState,
)
from circuitlab.errors import CircuitlabError

__all__ = [
    "SlipPipeline",
    "SlipStreamer",
    "run_batch",
]

_KEEP_CHOICES = ("filtered", "envelope")


# --------------------------------------------------------------------------- pipeline
class SlipPipeline:
    """The slip-detection pipeline for one configuration.

    Parameters
    ----------
    config
        A :class:`SlipConfig` (see :func:`circuitlab.dsp.presets.preset`).

    Attributes
    ----------
    config : SlipConfig
    sos : numpy.ndarray
        The designed filter network, shape ``(n_sections, 6)``.

    Examples
    --------
    Streaming in chunks gives the batch result:

    >>> import numpy as np
    >>> from circuitlab.dsp.presets import preset
    >>> pipeline = SlipPipeline(preset("fsr"))
    >>> x = np.random.default_rng(0).normal(size=(2, 1000))
    >>> batch = pipeline.run_batch(x)
    >>> state = pipeline.initial_state(2)
    >>> first, state = pipeline.process(x[:, :300], state)
    >>> second, state = pipeline.process(x[:, 300:], state)
    >>> bool(np.array_equal(np.concatenate([first.decision, second.decision]), batch.decision))
    True
    """

    def __init__(self, config: SlipConfig) -> None:
        from scipy.signal import sosfilt_zi

        if not isinstance(config, SlipConfig):
            raise CircuitlabError(f"SlipPipeline needs a SlipConfig, got {type(config).__name__}")
        self.config = config
        self.sos = _frozen(np.ascontiguousarray(config.sos(), dtype=np.float64))
        self._zi_unit = _frozen(np.ascontiguousarray(sosfilt_zi(self.sos), dtype=np.float64))

    def __repr__(self) -> str:
        return f"SlipPipeline({self.config.name!r}, {self.sos.shape[0]} sections)"

    # -- stages
    def stages(self) -> tuple[Any, ...]:
        """The composable stages, in order (filter, rectifier, envelope, decision, logic)."""
        c = self.config
        return (
            SosFilterStage(self.sos, c.filter_initial),
            RectifierStage(c.rectify, c.power),
            RmsEnvelopeStage(c.envelope_samples, c.envelope_divisor_value, c.envelope_root),
            DecisionStage(c.effective_decision_window, c.threshold, c.decision),
            ChannelLogicStage(c.groups),
        )

    def initial_state(self, n_channels: int) -> SlipState:
        """State before the first sample, for ``n_channels`` channels."""
        _group_matrix(self.config, n_channels)  # validates the channel count
        c = self.config
        return SlipState(
            0,
            FilterState.initial(n_channels, self.sos.shape[0]),
            WindowState.initial(n_channels, c.envelope_samples),
            DecisionState.initial(n_channels, c.effective_decision_window, c.decision),
        )

    def _check_keep(self, keep: Iterable[str]) -> frozenset[str]:
        keep_set = frozenset(keep)
        unknown = sorted(keep_set - set(_KEEP_CHOICES))
        if unknown:
            raise CircuitlabError(
                f"keep: unknown item(s) {', '.join(unknown)}; choose from {', '.join(_KEEP_CHOICES)}"
            )
        return keep_set

    def process(
        self,
        x: np.ndarray,
        state: SlipState | None = None,
        *,
        keep: Iterable[str] = (),
        method: Literal["fused", "stages"] = "fused",
    ) -> tuple[SlipDetection, SlipState]:
        """Process a chunk ``x`` ``(n_channels, n_samples)``, maybe empty, from ``state`` (None: :meth:`initial_state`).

        Returns the chunk's :class:`SlipDetection` (``start_index = state.count``) and the :class:`SlipState`
        after it; ``state`` is unchanged.  ``keep``: intermediate signals (``"filtered"``, ``"envelope"``);
        ``method``: ``"fused"`` (one compiled pass) or ``"stages"`` (the stages in turn, same arithmetic).
        Wrong shape or channel count, non-finite samples, ``alignment="forward"`` (use :meth:`run_batch`): CircuitlabError."""
        if self.config.alignment == "forward":
            raise CircuitlabError(
                "alignment='forward' labels each window at its first sample, which needs samples "
                "that have not arrived yet: use run_batch (offline), or alignment='trailing'"
            )
        return self._process(x, state, keep, method)

    def _process(
        self, x: np.ndarray, state: SlipState | None, keep: Iterable[str], method: str
    ) -> tuple[SlipDetection, SlipState]:
        """:meth:`process` without the causality check (trailing windows; see :meth:`run_batch`)."""
        keep_set = self._check_keep(keep)
        x = _as_signal(x, n_channels=None if state is None else state.n_channels)
        if state is None:
            state = self.initial_state(x.shape[0])
        group_matrix, group_names = _group_matrix(self.config, x.shape[0])
        if method == "stages":
            return self._process_stages(x, state, keep_set, group_names)
        if method != "fused":
            raise CircuitlabError(f"method must be 'fused' or 'stages', got {method!r}")
        c = self.config
        n_channels, n_samples = x.shape
        h = c.envelope_samples
        zi, started = state.filter.mutable()
        env_prefix, env_suffix, env_buffer = state.envelope.mutable()
        dec_prefix, dec_suffix, dec_buffer = state.decision.window.mutable()
        run = state.decision.run_length.copy()
        hd = c.effective_decision_window
        filtered = np.empty_like(x) if "filtered" in keep_set else np.empty((1, 1))
        envelope = np.empty_like(x) if "envelope" in keep_set else np.empty((1, 1))
        decisions = np.empty((n_channels, n_samples), dtype=np.bool_)
        x_view = _readonly_view(x)  # one compiled specialisation, writable input or not
        code = kernels.fused_kernel(
            x_view, self.sos, zi, started, self._zi_unit, c.filter_initial == "steady",
            c.rectify == "half", _power_code(c.power), c.power,
            h, state.envelope.count % h, env_prefix, env_suffix, env_buffer,
            kernels.DECISION_MEAN if c.decision in ("mean", "whole-window") else kernels.DECISION_ALL,
            c.threshold, hd, state.decision.window.count % state.decision.window.window,
            dec_prefix, dec_suffix, dec_buffer, run, 1.0 / c.envelope_divisor_value, c.envelope_root,
            "filtered" in keep_set, filtered, "envelope" in keep_set, envelope, decisions,
        )
        if code >= 0:
            _raise_blown_up(x, code, state.count)
        if c.decision == "whole-window":  # the window mean must exceed at every one of h_d positions
            kernels.run_length_kernel(decisions.astype(np.float64), 0.5, hd, run, decisions)
        groups = np.empty((group_matrix.shape[0], n_samples), dtype=np.bool_)
        final = np.empty(n_samples, dtype=np.bool_)
        kernels.channel_logic_kernel(decisions, group_matrix, groups, final)
        mean_mode = c.decision in ("mean", "whole-window")
        new_state = SlipState(
            state.count + n_samples,
            FilterState(_frozen(zi), _frozen(started)),
            WindowState(state.envelope.count + n_samples, _frozen(env_prefix), _frozen(env_suffix),
                        _frozen(env_buffer)),
            DecisionState(
                WindowState(
                    state.decision.window.count + (n_samples if mean_mode else 0),
                    _frozen(dec_prefix), _frozen(dec_suffix), _frozen(dec_buffer),
                ),
                _frozen(run),
            ),
        )
        result = SlipDetection(
            config=c,
            start_index=state.count,
            decision=_frozen(final),
            group_decisions=_frozen(groups),
            group_names=group_names,
            channel_decisions=_frozen(decisions),
            filtered=_frozen(filtered) if "filtered" in keep_set else None,
            envelope=_frozen(envelope) if "envelope" in keep_set else None,
        )
        return result, new_state

    def _process_stages(
        self, x: np.ndarray, state: SlipState, keep: frozenset[str], group_names: tuple[str, ...]
    ) -> tuple[SlipDetection, SlipState]:
        _check_finite(x, state.count)
        filter_stage, rectifier, envelope_stage, decision_stage, logic = self.stages()
        filtered, filter_state = filter_stage.process(x, state.filter)
        rectified, _ = rectifier.process(filtered)
        envelope, envelope_state = envelope_stage.process(rectified, state.envelope)
        decisions, decision_state = decision_stage.process(envelope, state.decision)
        groups = logic.group_decisions(decisions)
        final = np.logical_or.reduce(groups, axis=0)
        result = SlipDetection(
            config=self.config,
            start_index=state.count,
            decision=_frozen(final),
            group_decisions=_frozen(groups),
            group_names=group_names,
            channel_decisions=_frozen(decisions),
            filtered=_frozen(filtered) if "filtered" in keep else None,
            envelope=_frozen(envelope) if "envelope" in keep else None,
        )
        new_state = SlipState(state.count + x.shape[1], filter_state, envelope_state, decision_state)
        return result, new_state

    def run_batch(
        self, x: np.ndarray, *, keep: Iterable[str] = (), method: Literal["fused", "stages"] = "fused"
    ) -> SlipDetection:
        """Process a whole recording ``x`` from the initial state (``keep``, ``method``: :meth:`process`).

        With ``alignment="forward"`` each window's value is labelled at its first sample (thesis eq.
        4.8); the last samples, whose window runs past the record, are OFF."""
        result, _ = self._process(x, None, keep, method)
        if self.config.alignment == "forward":
            result = _align_forward(result, *self.config.alignment_lag)
        return result

    def streamer(self, n_channels: int, state: SlipState | None = None) -> "SlipStreamer":
        """A :class:`SlipStreamer` for one-sample-at-a-time processing."""
        if self.config.alignment == "forward":
            raise CircuitlabError(
                "alignment='forward' is offline only (each window is labelled at its first "
                "sample): a streamer needs alignment='trailing'"
            )
        return SlipStreamer(self, n_channels, state)


def _shift_earlier(array: np.ndarray, lag: int, fill: Any) -> np.ndarray:
    """``array`` moved ``lag`` samples earlier along the last axis, the end filled with ``fill``."""
    if lag == 0:
        return array
    out = np.full_like(array, fill)
    if lag < array.shape[-1]:
        out[..., : array.shape[-1] - lag] = array[..., lag:]
    return out


def _align_forward(result: SlipDetection, envelope_lag: int, decision_lag: int) -> SlipDetection:
    """Relabel a causal batch result at the windows' first samples (eq. 4.8, W_i = [i .. i+h]).

    The causal value at sample ``n`` belongs to the window that starts
    ``lag`` samples earlier.  The last ``lag`` samples have no complete
    window inside the record: their decisions are OFF and their envelope 0.
    """
    channels = _shift_earlier(np.asarray(result.channel_decisions), decision_lag, False)
    config = result.config
    group_matrix, _ = _group_matrix(config, channels.shape[0])
    groups = np.empty((group_matrix.shape[0], channels.shape[1]), dtype=np.bool_)
    final = np.empty(channels.shape[1], dtype=np.bool_)
    kernels.channel_logic_kernel(np.ascontiguousarray(channels), group_matrix, groups, final)
    envelope = None
    if result.envelope is not None:
        envelope = _frozen(_shift_earlier(np.array(result.envelope), envelope_lag, 0.0))
    return SlipDetection(
        config=config, start_index=result.start_index, decision=_frozen(final),
        group_decisions=_frozen(groups), group_names=result.group_names,
        channel_decisions=_frozen(channels), filtered=result.filtered, envelope=envelope,
    )


class SlipStreamer:
    """Allocation-free per-sample slip detector (the real-time path).

    Unlike :meth:`SlipPipeline.process`, a streamer owns mutable state and
    updates it in place: :meth:`step` takes one sample per channel and
    returns the final decision.  Its decisions equal those of the batch run,
    bit for bit.

    Parameters
    ----------
    pipeline
        The pipeline to run.
    n_channels
        Number of channels.
    state
        Starting state (default: the initial state).

    Examples
    --------
    >>> import numpy as np
    >>> from circuitlab.dsp.presets import preset
    >>> streamer = SlipPipeline(preset("fsr")).streamer(1)
    >>> streamer.step(np.array([0.0]))
    False
    """

    def __init__(self, pipeline: SlipPipeline, n_channels: int, state: SlipState | None = None) -> None:
        self.pipeline = pipeline
        c = pipeline.config
        if state is None:
            state = pipeline.initial_state(n_channels)
        elif state.n_channels != n_channels:
            raise CircuitlabError(f"state is for {state.n_channels} channels, not {n_channels}")
        self._groups, self.group_names = _group_matrix(c, n_channels)
        self._count = state.count
        self._zi, self._started = state.filter.mutable()
        self._env = state.envelope.mutable()
        self._env_count = state.envelope.count
        self._dec = state.decision.window.mutable()
        self._dec_count = state.decision.window.count
        self._run = state.decision.run_length.copy()
        self._mean = c.decision in ("mean", "whole-window")
        self._whole_window = c.decision == "whole-window"
        self._x = np.zeros((n_channels, 1))
        self._x_view = _readonly_view(self._x)
        self._decisions = np.zeros((n_channels, 1), dtype=np.bool_)
        self._group_out = np.zeros((self._groups.shape[0], 1), dtype=np.bool_)
        self._final = np.zeros(1, dtype=np.bool_)
        self._dummy = np.empty((1, 1))
        self._h = c.envelope_samples
        self._env_scale = 1.0 / c.envelope_divisor_value
        self._env_root = c.envelope_root
        self._hd = c.effective_decision_window
        self._hd_state = state.decision.window.window
        self._args_static = (
            pipeline.sos, pipeline._zi_unit, c.filter_initial == "steady", c.rectify == "half",
            _power_code(c.power), c.power,
        )
        self._decision_code = kernels.DECISION_MEAN if self._mean else kernels.DECISION_ALL
        self._threshold = c.threshold

    @property
    def count(self) -> int:
        """Samples processed so far."""
        return self._count

    @property
    def channel_decisions(self) -> np.ndarray:
        """Per-channel decisions of the last sample (a copy), shape ``(n_channels,)``."""
        return self._decisions[:, 0].copy()

    @property
    def group_decisions(self) -> np.ndarray:
        """Group decisions of the last sample (a copy), shape ``(n_groups,)``."""
        return self._group_out[:, 0].copy()

    def step(self, sample: np.ndarray) -> bool:
        """Process one sample per channel and return the final decision.

        Parameters
        ----------
        sample
            Shape ``(n_channels,)``.

        Returns
        -------
        bool
            Slip ON/OFF after channel logic.
        """
        self._x[:, 0] = sample
        sos, zi_unit, steady, half, power_code, power = self._args_static
        env_prefix, env_suffix, env_buffer = self._env
        dec_prefix, dec_suffix, dec_buffer = self._dec
        code = kernels.fused_kernel(
            self._x_view, sos, self._zi, self._started, zi_unit, steady, half, power_code, power,
            self._h, self._env_count % self._h, env_prefix, env_suffix, env_buffer,
            self._decision_code, self._threshold, self._hd, self._dec_count % self._hd_state,
            dec_prefix, dec_suffix, dec_buffer, self._run, self._env_scale, self._env_root,
            False, self._dummy, False, self._dummy, self._decisions,
        )
        if code >= 0:
            _raise_blown_up(self._x, code, self._count)
        if self._whole_window:
            kernels.run_length_kernel(
                self._decisions.astype(np.float64), 0.5, self._hd, self._run, self._decisions
            )
        kernels.channel_logic_kernel(self._decisions, self._groups, self._group_out, self._final)
        self._count += 1
        self._env_count += 1
        if self._mean:
            self._dec_count += 1
        return bool(self._final[0])

    def state(self) -> SlipState:
        """Snapshot of the current state (immutable copies)."""
        return SlipState(
            self._count,
            FilterState(_frozen(self._zi.copy()), _frozen(self._started.copy())),
            WindowState(self._env_count, *(_frozen(a.copy()) for a in self._env)),
            DecisionState(
                WindowState(self._dec_count, *(_frozen(a.copy()) for a in self._dec)),
                _frozen(self._run.copy()),
            ),
        )


def run_batch(
    x: np.ndarray, config: SlipConfig, *, keep: Iterable[str] = ()
) -> SlipDetection:
    """Run the pipeline of ``config`` over a whole recording (:meth:`SlipPipeline.run_batch`).

    Parameters
    ----------
    x, config
        Samples ``(n_channels, n_samples)``, and the pipeline configuration.
    keep
        ``"filtered"`` and/or ``"envelope"`` to keep intermediate signals.

    Examples
    --------
    >>> from circuitlab.dsp.presets import preset
    >>> result = run_batch(np.zeros((16, 380)), preset("mems"), keep=("envelope",))
    >>> result.decision.shape, result.envelope.shape
    ((380,), (16, 380))
    """
    return SlipPipeline(config).run_batch(x, keep=keep)
