"""Result objects of the time-domain and DC-sweep analyses.

:class:`TransientResult` and :class:`DcSweepResult` are produced by the native
engine (:func:`circuitlab.analysis.tran.transient`,
:func:`circuitlab.analysis.dc_sweep.dc_sweep`) and by the ngspice engine
(:mod:`circuitlab.analysis.ngspice`), so that both can be compared directly.

Signals are keyed by SPICE-style names in lower case: ``"v(env)"`` for a node
voltage, ``"i(v1)"`` for a branch current.  Look-ups accept a bare node name
(``result["env"]``) and are case-insensitive.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from circuitlab.errors import AnalysisError

__all__ = ["TransientResult", "DcSweepResult", "signal_key"]


def signal_key(name: str) -> str:
    """Normalized signal name: ``"env"`` -> ``"v(env)"``, ``"V(Env)"`` -> ``"v(env)"``.

    Signals of the time-domain results are keyed by this form, so node names
    and SPICE-style names find the same column regardless of case.

    Parameters
    ----------
    name
        A node name (``"out"``, ``"X1.a"``) or a signal written
        ``v(node)`` / ``i(source)``, any case; surrounding blanks are ignored.

    Returns
    -------
    str
        Lower-case ``v(node)`` or ``i(name)``; a bare name is a node voltage.

    Examples
    --------
    >>> signal_key("V(Env)"), signal_key(" i(V1) "), signal_key("X1.OUT")
    ('v(env)', 'i(v1)', 'v(x1.out)')
    """
    text = str(name).strip().lower()
    if len(text) > 3 and text[1] == "(" and text.endswith(")") and text[0] in "vi":
        return text
    return f"v({text})"


def _normalize_signals(signals: Mapping[str, Any], length: int, what: str) -> dict[str, np.ndarray]:
    result: dict[str, np.ndarray] = {}
    for name, values in signals.items():
        array = np.array(values, dtype=float)  # a copy: the caller's arrays stay writable
        if array.shape[-1:] != (length,):
            raise AnalysisError(
                f"signal {name!r} has shape {array.shape}, expected {length} values along {what}")
        array.setflags(write=False)
        result[signal_key(name)] = array
    return result


def _lookup(signals: Mapping[str, np.ndarray], name: str) -> np.ndarray:
    key = signal_key(name)
    try:
        return signals[key]
    except KeyError:
        known = ", ".join(signals) or "none"
        raise AnalysisError(f"no signal {name!r} in the result (signals: {known})") from None


def _csv_text(columns: Sequence[np.ndarray], header: Sequence[str]) -> str:
    from circuitlab.analysis.csv_format import format_columns

    return ",".join(header) + "\n" + format_columns(np.column_stack(columns))


class _SignalTable:
    """What both result types share: signals keyed ``v(node)`` along one axis."""

    signals: Mapping[str, np.ndarray]

    @property
    def names(self) -> tuple[str, ...]:
        """Signal names in order."""
        return tuple(self.signals)

    def __getitem__(self, name: str) -> np.ndarray:
        return _lookup(self.signals, name)

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and signal_key(name) in self.signals

    def _write(self, axis: np.ndarray, axis_name: str, path: Any, nodes: Sequence[str] | None,
               inputs: Sequence[Any]) -> str:
        names = [signal_key(n) for n in nodes] if nodes is not None else list(self.signals)
        columns = [axis] + [_lookup(self.signals, n) for n in names]
        text = _csv_text(columns, [axis_name] + names)
        if path is not None:
            from circuitlab.io.files import atomic_write_text

            atomic_write_text(path, text, inputs=list(inputs))
        return text

    def _plot(self, axis: np.ndarray, ax: Any, nodes: Sequence[str] | None, **kwargs: Any) -> Any:
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        names = [signal_key(n) for n in nodes] if nodes is not None else list(self.signals)
        for name in names:
            ax.plot(axis, _lookup(self.signals, name), label=name, **kwargs)
        if names:
            ax.legend()
        return ax


@dataclass(frozen=True)
class TransientResult(_SignalTable):
    """Node voltages (and branch currents) against time.

    Parameters
    ----------
    time
        Time points in seconds, strictly increasing, shape ``(n,)``.
    signals
        Signal arrays of shape ``(n,)`` keyed ``"v(node)"`` / ``"i(element)"``.
    metadata
        What produced the result: engine, method, step statistics, options.

    Examples
    --------
    >>> import numpy as np
    >>> result = TransientResult(time=np.array([0.0, 1.0]), signals={"v(out)": np.array([0.0, 2.0])})
    >>> float(result.at(0.25)["v(out)"])
    0.5
    """

    time: np.ndarray
    signals: Mapping[str, np.ndarray]
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        time = np.array(self.time, dtype=float)
        if time.ndim != 1:
            raise AnalysisError("transient time must be one-dimensional")
        if time.size > 1 and np.any(np.diff(time) < 0):
            raise AnalysisError("transient time points must be non-decreasing")
        time.setflags(write=False)
        object.__setattr__(self, "time", time)
        object.__setattr__(self, "signals", _normalize_signals(self.signals, time.size, "time"))
        object.__setattr__(self, "metadata", dict(self.metadata))

    def voltage(self, node: str) -> np.ndarray:
        """The voltage of ``node`` against time."""
        return _lookup(self.signals, f"v({node})" if not node.lower().startswith("v(") else node)

    def at(self, time: float | Sequence[float] | np.ndarray) -> dict[str, np.ndarray]:
        """Signals linearly interpolated at ``time`` (seconds)."""
        times = np.asarray(time, dtype=float)
        return {name: np.interp(times, self.time, values) for name, values in self.signals.items()}

    # ---------------------------------------------------------- resample
    def resample(
        self,
        step: float | None = None,
        *,
        start: float | None = None,
        stop: float | None = None,
        times: Sequence[float] | np.ndarray | None = None,
    ) -> "TransientResult":
        """The result linearly interpolated onto a uniform grid (or onto ``times``).

        Parameters
        ----------
        step
            Grid step in seconds; the grid is ``start, start + step, ...`` up
            to ``stop`` (both default to the ends of the simulated interval).
        start, stop
            Grid limits in seconds.
        times
            Explicit time points instead of a uniform grid.
        """
        if times is not None:
            if step is not None or start is not None or stop is not None:
                raise TypeError("give either times= or step=/start=/stop=, not both")
            grid = np.asarray(times, dtype=float)
        else:
            if step is None or not step > 0:
                raise AnalysisError("resample needs a positive step")
            first = float(self.time[0]) if start is None else float(start)
            last = float(self.time[-1]) if stop is None else float(stop)
            count = int(np.floor((last - first) / step * (1 + 1e-12) + 1e-9)) + 1
            grid = first + step * np.arange(max(count, 1))
        from circuitlab.analysis.csv_format import interpolate_columns

        stacked = np.array(list(self.signals.values())) if self.signals else np.zeros((0, self.time.size))
        values = interpolate_columns(self.time, stacked, grid)
        signals = {name: values[k] for k, name in enumerate(self.signals)}
        metadata = {**self.metadata, "resampled_step": step}
        return TransientResult(time=grid, signals=signals, metadata=metadata)

    # ------------------------------------------------------------ export
    def to_csv(self, path: str | os.PathLike[str] | None = None, *, step: float | None = None,
               nodes: Sequence[str] | None = None, inputs: Sequence[Any] = ()) -> str:
        """Write (or return) CSV text: a ``time_s`` column then one column per signal.

        Parameters
        ----------
        path
            Destination file, written atomically; ``None`` only returns the text.
        step
            Resample onto a uniform grid of this step first.
        nodes
            Signals to write (default all), e.g. ``["env"]`` or ``["v(env)", "i(v1)"]``.
        inputs
            Input files of the run, which must not be overwritten.
        """
        result = self.resample(step) if step is not None else self
        return result._write(result.time, "time_s", path, nodes, inputs)

    def plot(self, ax: Any = None, *, nodes: Sequence[str] | None = None, **kwargs: Any) -> Any:
        """Plot signals against time on ``ax`` (a new figure if ``None``); returns the axes."""
        ax = self._plot(self.time, ax, nodes, **kwargs)
        names = [signal_key(n) for n in nodes] if nodes is not None else list(self.signals)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("voltage (V)" if all(n.startswith("v(") for n in names) else "value")
        title = self.metadata.get("title")
        if title:
            ax.set_title(str(title))
        return ax


@dataclass(frozen=True)
class DcSweepResult(_SignalTable):
    """Signals against a swept source value or ``.param``.

    Parameters
    ----------
    parameter
        Name of the swept source or ``.param`` (as given by the user).
    values
        Swept values, shape ``(n,)``.
    signals
        Signal arrays of shape ``(n,)`` keyed ``"v(node)"`` / ``"i(element)"``.
    metadata
        What produced the result (engine, iterations per point, ...).
    """

    parameter: str
    values: np.ndarray
    signals: Mapping[str, np.ndarray]
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        values = np.array(self.values, dtype=float)
        if values.ndim != 1:
            raise AnalysisError("sweep values must be one-dimensional")
        values.setflags(write=False)
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "signals", _normalize_signals(self.signals, values.size, "the sweep"))
        object.__setattr__(self, "metadata", dict(self.metadata))

    def voltage(self, node: str) -> np.ndarray:
        """The voltage of ``node`` against the swept value."""
        return _lookup(self.signals, node)

    def to_csv(self, path: str | os.PathLike[str] | None = None, *,
               nodes: Sequence[str] | None = None, inputs: Sequence[Any] = ()) -> str:
        """Write (or return) CSV text: the swept value column, then one column per signal."""
        return self._write(self.values, self.parameter, path, nodes, inputs)

    def plot(self, ax: Any = None, *, nodes: Sequence[str] | None = None, **kwargs: Any) -> Any:
        """Plot signals against the swept value; returns the axes."""
        ax = self._plot(self.values, ax, nodes, **kwargs)
        ax.set_xlabel(self.parameter)
        if self.metadata.get("log"):
            ax.set_xscale("log")
        return ax
