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
from dataclasses import field
from typing import Any

import numpy as np

from circuitlab.analysis.results_export import dataframe, plain, write_csv
from circuitlab.data_classes import dataclass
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


def _is_plain(value: Any) -> bool:
    """Whether ``value`` exports as plain data (numbers, text, arrays, lists and dicts of them)."""
    try:
        plain(value)
    except AnalysisError:
        return False
    return True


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

    def _table(self, axis: np.ndarray, axis_name: str, nodes: Sequence[str] | None) -> dict[str, np.ndarray]:
        names = [signal_key(n) for n in nodes] if nodes is not None else list(self.signals)
        return {axis_name: axis, **{name: _lookup(self.signals, name) for name in names}}

    def _write(self, axis: np.ndarray, axis_name: str, path: Any, nodes: Sequence[str] | None,
               inputs: Sequence[Any]) -> str:
        columns = self._table(axis, axis_name, nodes)
        return write_csv(_csv_text(list(columns.values()), list(columns)), path, inputs)

    def _dict(self, axis: np.ndarray, axis_name: str) -> dict[str, Any]:
        return {axis_name: plain(axis), "signals": plain(dict(self.signals)),
                "metadata": plain({key: value for key, value in self.metadata.items()
                                   if _is_plain(value)})}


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
        """CSV text, written atomically to ``path`` (never over ``inputs``): ``time_s``, then ``nodes``.

        ``nodes`` defaults to every signal; ``step`` resamples onto a uniform grid first.

        Examples
        --------
        >>> result = TransientResult(time=np.array([0.0, 1e-3, 2e-3]), signals={"v(out)": np.array([0.0, 0.5, 1.0])})
        >>> print(result.to_csv(nodes=["out"], step=0.5e-3))
        time_s,v(out)
        0,0
        0.0005,0.25
        0.001,0.5
        0.0015,0.75
        0.002,1
        """
        result = self.resample(step) if step is not None else self
        return result._write(result.time, "time_s", path, nodes, inputs)

    def step_statistics(self) -> str:
        """One line of the built-in engine's step statistics (steps, Newton iterations, kernel time).

        Raises
        ------
        circuitlab.errors.AnalysisError
            For a result without them (the ngspice engine reports none).
        """
        meta = self.metadata
        if "accepted_steps" not in meta:
            engine = meta.get("engine", "this")
            raise AnalysisError(f"step statistics are not available from the {engine} engine: it reports "
                                "none (the builtin engine does)")
        return (f"tran: {meta['accepted_steps']} steps accepted, {meta['rejected_steps']} rejected, "
                f"{meta['newton_iterations']} Newton iterations, {meta['factorizations']} "
                f"factorizations, kernel {meta['kernel_seconds']:.3f} s"
                f"{' (compiled now)' if meta.get('kernel_compiled') else ''}")

    def to_dataframe(self, *, step: float | None = None, nodes: Sequence[str] | None = None) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        result = self.resample(step) if step is not None else self
        return dataframe(result._table(result.time, "time_s", nodes))

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able data: ``time_s``, ``signals`` (name -> list) and the plain metadata."""
        return self._dict(self.time, "time_s")

    def plot(self, ax: Any = None, *, nodes: Sequence[str] | None = None, **options: Any) -> Any:
        """Signals against time: :func:`circuitlab.figures.transient_figure` (options passed on).

        Returns
        -------
        matplotlib.figure.Figure
        """
        from circuitlab.figures import transient_figure

        names = [signal_key(n) for n in nodes] if nodes is not None else list(self.signals)
        options.setdefault("title", str(self.metadata.get("title") or ""))
        return transient_figure(self.time, {name: _lookup(self.signals, name) for name in names}, ax=ax,
                                **options)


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

    def to_dataframe(self, *, nodes: Sequence[str] | None = None) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._table(self.values, self.parameter, nodes))

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able data: ``parameter``, ``values``, ``signals`` and the plain metadata."""
        return {"parameter": self.parameter, **self._dict(self.values, "values")}

    def plot(self, ax: Any = None, *, nodes: Sequence[str] | None = None, **options: Any) -> Any:
        """Signals against the swept value: :func:`circuitlab.figures.curve_family_figure`.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from circuitlab.figures import curve_family_figure

        names = [signal_key(n) for n in nodes] if nodes is not None else list(self.signals)
        curves = np.array([_lookup(self.signals, name) for name in names]).reshape(len(names), self.values.size)
        options.setdefault("ylabel", "value" if any(n.startswith("i(") for n in names) else "voltage (V)")
        options.setdefault("title", str(self.metadata.get("title") or ""))
        options.setdefault("xscale", "log" if self.metadata.get("log") else "linear")
        return curve_family_figure(self.values, curves, names, xlabel=self.parameter, ax=ax, **options)
