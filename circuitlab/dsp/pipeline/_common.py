"""Helpers shared by the slip-pipeline modules (array freezing, input and window checks).

Private module: the public API is :mod:`circuitlab.dsp.pipeline`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from circuitlab.errors import CircuitlabError, SpecificationError


# --------------------------------------------------------------------------- helpers
def _frozen(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def _readonly_view(array: np.ndarray) -> np.ndarray:
    view = array.view()
    view.setflags(write=False)
    return view


def _power_code(power: float) -> int:
    for code in (1, 2, 3):
        if power == code:
            return code
    return 0


def _as_signal(x: Any, *, n_channels: int | None = None) -> np.ndarray:
    array = np.asarray(x, dtype=np.float64)
    if array.ndim != 2:
        raise CircuitlabError(
            f"signals must have shape (n_channels, n_samples), got an array of shape {array.shape}"
        )
    if n_channels is not None and array.shape[0] != n_channels:
        raise CircuitlabError(
            f"the state is for {n_channels} channels but the signal has {array.shape[0]}"
        )
    return np.ascontiguousarray(array)


def _raise_not_finite(x: np.ndarray, flat_index: int, start: int) -> None:
    channel, sample = divmod(int(flat_index), x.shape[1])
    raise CircuitlabError(
        f"input value {float(x[channel, sample])!r} at channel {channel + 1}, sample {start + sample} "
        "is not finite; clean or interpolate the recording first"
    )


def _raise_blown_up(x: np.ndarray, channel: int, start: int) -> None:
    _check_finite(x, start)
    raise CircuitlabError(
        f"the filter output of channel {channel + 1} overflowed (input values up to "
        f"{float(np.max(np.abs(x[channel]))):.3g}); scale the input down"
    )


def _check_finite(x: np.ndarray, start: int) -> None:
    finite = np.isfinite(x)
    if not finite.all():
        flat = int(np.flatnonzero(~finite.ravel())[0])
        _raise_not_finite(x, flat, start)


def _positive_window(value: object, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or int(value) < 1:
        raise SpecificationError(f"{name} must be a positive number of samples, got {value!r}")
    return int(value)
