"""Transient waveforms of independent sources: SIN, PULSE, PWL (inline, file, arrays).

The definitions follow ngspice (``vsrcload.c``):

``SIN(VO VA [FREQ [TD [THETA [PHASE]]]])``
    ``VO + VA sin(PHASE)`` until ``TD``, then
    ``VO + VA exp(-THETA (t - TD)) sin(2 pi FREQ (t - TD) + PHASE)``;
    FREQ defaults to ``1 / stop``, PHASE is in degrees.
``PULSE(V1 V2 [TD [TR [TF [PW [PER [NP]]]]]])``
    TR and TF default to the output step, PW and PER to the stop time.
    NP (ngspice) is the number of pulses: after ``TD + NP * PER`` the value
    stays V1 and there are no more corners; 0 (the default) repeats forever.
    A fractional NP cuts the last period there, as ngspice does.
``PWL(t1 v1 t2 v2 ...) [r=T] [td=T]`` and ``PWL(file=name.txt)``
    Piecewise linear, constant before the first and after the last point;
    ``td`` delays the whole waveform, ``r`` repeats it from time ``r``.  A
    file holds two whitespace- or comma-separated columns (time, value);
    ``#``, ``*`` and ``;`` start comments.  A relative file name is looked up
    next to the netlist first.

Waveforms can also be given as arrays through the API (:func:`pwl_from_arrays`).  Breakpoints
and why the evaluators use only :mod:`math`: docs/analysis.md, "Source waveforms".
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import field
from pathlib import Path
from typing import Any

import numpy as np

from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError, CircuitlabError, NetlistError
from circuitlab.netlist.circuit import resolve_data_file

__all__ = [
    "WaveformSpec",
    "compile_waveform",
    "constant",
    "pwl_from_arrays",
    "read_pwl_file",
    "pack_waveforms",
    "PackedWaveforms",
    "CONSTANT",
    "SIN",
    "PULSE",
    "PWL",
]

CONSTANT = 0
SIN = 1
PULSE = 2
PWL = 3
PARAMETER_COUNT = 8
_KIND_NAMES = {CONSTANT: "DC", SIN: "SIN", PULSE: "PULSE", PWL: "PWL"}


# ------------------------------------------------------------ scalar evaluators
def sin_value(t: float, p) -> float:
    """SIN value at ``t``; ``p = (VO, VA, FREQ, TD, THETA, PHASE_rad, ...)``."""
    time = t - p[3]
    if time <= 0.0:
        return p[0] + p[1] * math.sin(p[5])
    return p[0] + p[1] * math.sin(2.0 * math.pi * p[2] * time + p[5]) * math.exp(-time * p[4])


def pulse_value(t: float, p) -> float:
    """PULSE value at ``t``; ``p = (V1, V2, TD, TR, TF, PW, PER, NP)`` (NP 0: no limit)."""
    v1 = p[0]
    v2 = p[1]
    tr = p[3]
    tf = p[4]
    pw = p[5]
    period = p[6]
    time = t - p[2]
    if p[7] > 0.0 and time > p[7] * period:  # after NP pulses (ngspice vsrcload.c)
        return v1
    if time > period:
        time -= period * math.floor(time / period)
    if time <= 0.0 or time >= tr + pw + tf:
        return v1
    if time >= tr and time <= tr + pw:
        return v2
    if time < tr:
        return v1 + (v2 - v1) * time / tr
    return v2 + (v1 - v2) * (time - (tr + pw)) / tf


def pwl_local_time(t: float, p, first: float, last: float) -> float:
    """Time inside the PWL table after the delay ``p[0]`` and repetition from ``p[1]``."""
    time = t - p[0]
    repeat = p[1]
    if repeat >= 0.0 and time > last and last > repeat:
        span = last - repeat
        time = repeat + (time - last) - span * math.floor((time - last) / span)
        if time <= repeat:
            time += span
    return time


def pwl_value(t: float, p, times, values, offset: int, length: int, cursor: int):
    """PWL value at ``t`` and the updated search ``cursor`` (index of the segment start)."""
    first = times[offset]
    last = times[offset + length - 1]
    time = pwl_local_time(t, p, first, last)
    if time <= first:
        return values[offset], 0
    if time >= last:
        return values[offset + length - 1], length - 1
    k = cursor
    if k < 0:
        k = 0
    if k > length - 2:
        k = length - 2
    while k > 0 and times[offset + k] > time:
        k -= 1
    while k < length - 2 and times[offset + k + 1] <= time:
        k += 1
    t0 = times[offset + k]
    t1 = times[offset + k + 1]
    v0 = values[offset + k]
    v1 = values[offset + k + 1]
    if t1 <= t0:
        return v1, k
    return v0 + (v1 - v0) * (time - t0) / (t1 - t0), k


def pulse_next_corner(t: float, p) -> float:
    """The first PULSE corner strictly after ``t`` (``inf`` if none, e.g. after NP pulses)."""
    delay = p[2]
    period = p[6]
    count = p[7]
    corners = (0.0, p[3], p[3] + p[5], p[3] + p[5] + p[4])
    end = math.inf  # TD + NP * PER: the last corner, if any
    cut = False  # whether the waveform jumps to V1 at ``end`` (a fractional NP cutting a pulse)
    if count > 0.0:
        end = delay + count * period
        local = (count - math.floor(count)) * period
        cut = local > 0.0 and local < p[3] + p[5] + p[4]
    if t < delay:
        return delay
    if t >= end:
        return math.inf
    k = math.floor((t - delay) / period)
    best = math.inf
    for cycle in range(int(k) - 1, int(k) + 2):
        if cycle < 0:
            continue
        base = delay + cycle * period
        for corner in corners:
            c = base + corner
            if c > t and c < best and c < end:
                best = c
    if cut and end < best:
        best = end
    return best


def first_greater(times, offset: int, length: int, value: float) -> int:
    """Index (0-based within the table) of the first time > ``value``; ``length`` if none."""
    lo = 0
    hi = length
    while lo < hi:
        mid = (lo + hi) // 2
        if times[offset + mid] <= value:
            lo = mid + 1
        else:
            hi = mid
    return lo


def pwl_next_corner(t: float, p, times, offset: int, length: int) -> float:
    """The first PWL point strictly after ``t`` (``inf`` if none)."""
    delay = p[0]
    repeat = p[1]
    last = times[offset + length - 1]
    local = t - delay
    if local < last or not (repeat >= 0.0 and last > repeat):
        k = first_greater(times, offset, length, local)
        if k < length:
            return times[offset + k] + delay
        return math.inf
    span = last - repeat
    base = last + math.floor((local - last) / span) * span - repeat
    for _ in range(3):
        k = first_greater(times, offset, length, local - base)
        if k < length:
            return times[offset + k] + base + delay
        base += span
    return math.inf


# ------------------------------------------------------------------ specs
@dataclass(frozen=True)
class WaveformSpec:
    """A numeric source waveform.

    Attributes
    ----------
    kind
        ``CONSTANT``, ``SIN``, ``PULSE`` or ``PWL``.
    parameters
        Eight numbers (see the module docstring for their meaning per kind;
        for PWL: delay, repeat start or -1).
    times, values
        The PWL table (empty otherwise).
    sampled
        A PWL read from a file or arrays: its points end steps but do not
        restart the integration order.
    """

    kind: int
    parameters: tuple[float, ...]
    times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    values: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sampled: bool = False

    @property
    def name(self) -> str:
        """SPICE name of the kind: ``"DC"``, ``"SIN"``, ``"PULSE"`` or ``"PWL"``."""
        return _KIND_NAMES[self.kind]

    def value(self, time: float | np.ndarray) -> float | np.ndarray:
        """Waveform value at ``time`` (scalar or array)."""
        scalar = np.ndim(time) == 0
        times = np.atleast_1d(np.asarray(time, dtype=float))
        p = self.parameters
        if self.kind == CONSTANT:
            out = np.full(times.shape, p[0])
        elif self.kind == SIN:
            out = np.array([sin_value(t, p) for t in times])
        elif self.kind == PULSE:
            out = np.array([pulse_value(t, p) for t in times])
        else:
            out = np.empty(times.shape)
            cursor = 0
            for k, t in enumerate(times):
                out[k], cursor = pwl_value(t, p, self.times, self.values, 0, self.times.size, cursor)
        return float(out[0]) if scalar else out

    def breakpoints(self, stop: float, *, start: float = 0.0) -> np.ndarray:
        """Corners in ``(start, stop]`` (for inspection; the kernel finds them lazily)."""
        result = []
        t = start
        for _ in range(10_000_000):
            t = self.next_breakpoint(t)
            if not t <= stop:
                break
            result.append(t)
        return np.array(result)

    def next_breakpoint(self, time: float) -> float:
        """The first corner strictly after ``time`` (``inf`` if none)."""
        p = self.parameters
        if self.kind == SIN:
            return p[3] if p[3] > time else math.inf
        if self.kind == PULSE:
            return pulse_next_corner(time, p)
        if self.kind == PWL:
            return pwl_next_corner(time, p, self.times, 0, self.times.size)
        return math.inf


def constant(value: float) -> WaveformSpec:
    """A constant (DC) waveform.

    Parameters
    ----------
    value
        The source value at every time (V for a voltage source, A for a
        current source).

    Returns
    -------
    WaveformSpec
        Of kind ``CONSTANT``, with ``value`` as its first parameter.

    Examples
    --------
    >>> spec = constant(2.5)
    >>> spec.name, spec.value(1.0), spec.next_breakpoint(0.0)
    ('DC', 2.5, inf)
    """
    return WaveformSpec(CONSTANT, (float(value),) + (0.0,) * (PARAMETER_COUNT - 1))


def pwl_from_arrays(time: Sequence[float] | np.ndarray, values: Sequence[float] | np.ndarray, *,
                    delay: float = 0.0, repeat: float | None = None,
                    sampled: bool = True) -> WaveformSpec:
    """A PWL waveform from arrays of times (s, non-decreasing) and values.

    Linear between the points, constant before the first and after the last
    one (as SPICE ``PWL``).

    Parameters
    ----------
    time
        Time points (s), non-decreasing (a repeated time makes a step).
    values
        Source values at the time points (V or A), as many as ``time``.
    delay
        Shift of the whole waveform (s), SPICE ``td=``.
    repeat
        Time inside the table (s, ``time[0] <= repeat < time[-1]``) from which
        the waveform repeats after its last point, SPICE ``r=``; ``None``: no
        repetition.
    sampled
        The points are samples (a recording, a file): they end time steps but
        do not restart the integration at first order, as the corners of an
        inline ``PWL(...)`` (``sampled=False``) do.

    Returns
    -------
    WaveformSpec
        Of kind ``PWL``, holding read-only copies of the arrays.

    Raises
    ------
    AnalysisError
        For empty or mismatched arrays, non-finite numbers, decreasing times
        or a ``repeat`` outside the table.

    Examples
    --------
    >>> spec = pwl_from_arrays([0, 1e-3], [0, 1])
    >>> spec.value(0.5e-3)
    0.5
    >>> triangle = pwl_from_arrays([0, 1e-3, 2e-3], [0, 1, 0], repeat=0.0)
    >>> triangle.value([2.5e-3, 3e-3, 4.5e-3])     # repeats every 2 ms
    array([0.5, 1. , 0.5])
    """
    times = np.asarray(time, dtype=float).ravel()
    data = np.asarray(values, dtype=float).ravel()
    if times.size != data.size or times.size == 0:
        raise AnalysisError("a PWL waveform needs as many values as time points (at least one)")
    if not (np.all(np.isfinite(times)) and np.all(np.isfinite(data))):
        raise AnalysisError("a PWL waveform has non-finite times or values")
    if np.any(np.diff(times) < 0):
        raise AnalysisError("PWL time points must not decrease")
    if repeat is not None and not (times[0] <= repeat < times[-1]):
        raise AnalysisError("PWL repeat time r must lie inside the table")
    times.setflags(write=False)
    data.setflags(write=False)
    parameters = (float(delay), -1.0 if repeat is None else float(repeat)) + (0.0,) * 6
    return WaveformSpec(PWL, parameters, times, data, sampled)


def read_pwl_file(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """Read a two-column (time, value) text file; raises :class:`NetlistError` on bad lines.

    Columns are separated by whitespace or commas; ``#``, ``*`` and ``;``
    start comments and blank lines are skipped.  Columns beyond the second
    are ignored.

    Parameters
    ----------
    path
        The file (as named by ``PWL(file=...)`` after resolving it next to
        the netlist).

    Returns
    -------
    (times, values)
        Two 1-D float arrays: times (s) and source values (V or A), unchecked
        (:func:`pwl_from_arrays` validates them).

    Raises
    ------
    NetlistError
        When the file cannot be read, or a line has fewer than two columns
        or a field that is not a plain number (with the file and line).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> folder = tempfile.TemporaryDirectory()
    >>> path = pathlib.Path(folder.name) / "ramp.txt"
    >>> _ = path.write_text("# t, v\\n0, 0\\n1e-3, 2.5\\n")
    >>> read_pwl_file(path)
    (array([0.   , 0.001]), array([0. , 2.5]))
    >>> folder.cleanup()
    """
    import io

    from circuitlab.budgets import BudgetError, InputFileError, read_input_file

    path = Path(path)
    try:  # a regular file within the input budget: never a device or FIFO (no hang, no endless read)
        data = read_input_file(path, "the file")
    except InputFileError as error:
        reason = error.message.replace("the file ", "", 1)
        raise NetlistError(f"cannot read PWL file {str(path)!r}: {reason}") from None
    except BudgetError as error:
        raise BudgetError(error.message.replace("the file", f"PWL file {str(path)!r}", 1)) from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise NetlistError(f"PWL file {str(path)!r} is not a text file") from None
    times: list[float] = []
    values: list[float] = []
    try:  # fast path: plain numbers
        table = np.loadtxt(io.StringIO(text), comments=("#", "*", ";"), delimiter=None, ndmin=2,
                           converters=None) if "," not in text else None
    except ValueError:
        table = None
    if table is not None and table.ndim == 2 and table.shape[1] >= 2:
        return table[:, 0].copy(), table[:, 1].copy()
    for number, line in enumerate(text.splitlines(), 1):
        stripped = line.split("#")[0].split(";")[0].strip()
        if not stripped or stripped.startswith("*"):
            continue
        fields = stripped.replace(",", " ").split()
        if len(fields) < 2:
            raise NetlistError("a PWL file line needs two columns (time value)", source=str(path),
                               line=number)
        try:
            times.append(float(fields[0]))
            values.append(float(fields[1]))
        except ValueError:
            # the line's text is not quoted: PWL(file=) may name any file (/etc/shadow)
            raise NetlistError("not a number in the PWL file's first two columns (time value)",
                               source=str(path), line=number) from None
    return np.array(times), np.array(values)


def _number(expression: Any, env: Mapping[str, Any] | None, what: str, element: str) -> float:
    try:
        value = expression.evaluate(env)
    except Exception as error:  # CircuitlabError (unknown .param...) - re-raise located
        from circuitlab.errors import CircuitlabError

        if isinstance(error, CircuitlabError):
            raise error.located(element=element) from None
        raise
    value = np.asarray(value, dtype=float)
    if value.ndim:
        raise AnalysisError(f"{what} must be a single number in a transient (no batch)",
                            element=element)
    return float(value)


def compile_waveform(
    waveform: Any,
    *,
    element: str,
    step: float,
    stop: float,
    env: Mapping[str, Any] | None = None,
    base_directory: str | os.PathLike[str] | None = None,
    data_roots: Sequence[Path] | None = None,
    data_roots_hint: str = "",
) -> WaveformSpec:
    """Numeric :class:`WaveformSpec` of an element's :class:`~circuitlab.netlist.elements.Waveform`.

    Parameters
    ----------
    waveform
        The parsed waveform (function name, argument expressions, options).
    element
        Designator of the source (for error messages).
    step, stop
        Output step and stop time of the analysis (SPICE defaults of TR/TF,
        PW/PER and FREQ depend on them).
    env
        ``.param`` values for the argument expressions.
    base_directory
        Folder for relative PWL file names (the netlist's folder).
    data_roots, data_roots_hint
        Folders a PWL file must resolve inside (a design's
        :attr:`~circuitlab.netlist.circuit.Circuit.data_roots`; None: anywhere)
        and the opt-out hint of the refusal.
    """
    function = waveform.function.upper()
    options = {key.lower(): value for key, value in waveform.options}
    args = [_number(a, env, f"{function} argument", element) for a in waveform.arguments]
    where = {"element": element}
    if function == "SIN":
        if options:
            raise NetlistError(f"SIN takes no options (got {', '.join(options)})", **where)
        if not 2 <= len(args) <= 6:
            raise NetlistError("SIN needs 2 to 6 values: VO VA [FREQ [TD [THETA [PHASE]]]]", **where)
        vo, va, freq, delay, theta, phase = (args + [0.0] * 6)[:6]
        if len(args) < 3 or freq == 0:
            freq = 1.0 / stop
        if freq < 0:
            raise NetlistError("SIN frequency must be positive", **where)
        p = (vo, va, freq, delay, theta, math.radians(phase), 0.0, 0.0)
        return WaveformSpec(SIN, p)
    if function == "PULSE":
        if options:
            raise NetlistError(f"PULSE takes no options (got {', '.join(options)})", **where)
        if not 2 <= len(args) <= 8:
            raise NetlistError("PULSE needs 2 to 8 values: V1 V2 [TD [TR [TF [PW [PER [NP]]]]]]", **where)
        v1, v2 = args[0], args[1]
        delay = args[2] if len(args) > 2 else 0.0
        rise = args[3] if len(args) > 3 and args[3] != 0 else step
        fall = args[4] if len(args) > 4 and args[4] != 0 else step
        width = args[5] if len(args) > 5 and args[5] != 0 else stop
        period = args[6] if len(args) > 6 and args[6] != 0 else stop
        if min(rise, fall, width, period) < 0 or delay < 0:
            raise NetlistError("PULSE times must not be negative", **where)
        if period <= 0:
            raise NetlistError("PULSE period must be positive", **where)
        count = args[7] if len(args) > 7 else 0.0
        if not (math.isfinite(count) and count >= 0):
            raise NetlistError(f"PULSE number of pulses NP must be >= 0 (0: no limit; got {count:g})",
                               **where)
        return WaveformSpec(PULSE, (v1, v2, delay, rise, fall, width, period, count))
    if function == "PWL":
        delay = _number(_parse(options.pop("td")), env, "PWL td", element) if "td" in options else 0.0
        repeat = _number(_parse(options.pop("r")), env, "PWL r", element) if "r" in options else None
        if "file" in options:
            name = options.pop("file")
            if args:
                raise NetlistError("PWL(file=...) takes no inline points", **where)
            try:
                path = resolve_data_file(name, base_directory, data_roots, data_roots_hint)
            except CircuitlabError as error:
                raise error.located(**where) from None
            if options:
                raise NetlistError(f"unknown PWL option(s) {', '.join(options)}", **where)
            times, values = read_pwl_file(path)
            try:
                return pwl_from_arrays(times, values, delay=delay, repeat=repeat, sampled=True)
            except AnalysisError as error:
                raise NetlistError(f"PWL file {name}: {error.message}", **where) from None
        if options:
            raise NetlistError(f"unknown PWL option(s) {', '.join(options)} (known: file, r, td)", **where)
        if len(args) < 2 or len(args) % 2:
            raise NetlistError("PWL needs time-value pairs: PWL(t1 v1 t2 v2 ...)", **where)
        try:
            return pwl_from_arrays(args[0::2], args[1::2], delay=delay, repeat=repeat, sampled=False)
        except AnalysisError as error:
            raise NetlistError(error.message, **where) from None
    raise NetlistError(f"waveform {function} is not supported (use SIN, PULSE or PWL)", **where)


def _parse(text: str) -> Any:
    from circuitlab.expressions import Expression
    from circuitlab.values import try_parse_value

    number = try_parse_value(text)
    if number is not None:
        return Expression.constant(number)
    return Expression.parse(text)


@dataclass(frozen=True)
class PackedWaveforms:
    """Waveforms as flat arrays for the compiled kernel."""

    kind: np.ndarray        # int64 (S,)
    parameters: np.ndarray  # float64 (S, 8)
    offset: np.ndarray      # int64 (S,)
    length: np.ndarray      # int64 (S,)
    reset: np.ndarray       # int64 (S,): restart the integration at this source's corners
    times: np.ndarray       # float64 (total,)
    values: np.ndarray      # float64 (total,)


def pack_waveforms(specs: Sequence[WaveformSpec]) -> PackedWaveforms:
    """Concatenate waveform specs into the arrays the kernel reads.

    Parameters
    ----------
    specs
        One :class:`WaveformSpec` per independent source, in source order.

    Returns
    -------
    PackedWaveforms
        Per source: ``kind``, the eight ``parameters``, ``offset`` and
        ``length`` of its PWL table in the shared ``times``/``values`` arrays,
        and ``reset`` (1 if its corners restart the integration: SIN, PULSE
        and inline PWL).  ``times``/``values`` hold a single zero when no
        source has a table (the arrays are never empty).

    Examples
    --------
    >>> packed = pack_waveforms([constant(1.0), pwl_from_arrays([0, 1e-3], [0, 2])])
    >>> packed.kind.tolist(), packed.offset.tolist(), packed.length.tolist(), packed.reset.tolist()
    ([0, 3], [0, 0], [0, 2], [0, 0])
    """
    count = len(specs)
    kind = np.zeros(count, dtype=np.int64)
    parameters = np.zeros((count, PARAMETER_COUNT))
    offset = np.zeros(count, dtype=np.int64)
    length = np.zeros(count, dtype=np.int64)
    reset = np.zeros(count, dtype=np.int64)
    times: list[np.ndarray] = []
    values: list[np.ndarray] = []
    position = 0
    for k, spec in enumerate(specs):
        kind[k] = spec.kind
        parameters[k, :] = spec.parameters
        offset[k] = position
        length[k] = spec.times.size
        reset[k] = 0 if spec.sampled or spec.kind == CONSTANT else 1
        if spec.times.size:
            times.append(np.asarray(spec.times, dtype=float))
            values.append(np.asarray(spec.values, dtype=float))
            position += spec.times.size
    all_times = np.concatenate(times) if times else np.zeros(1)
    all_values = np.concatenate(values) if values else np.zeros(1)
    return PackedWaveforms(kind, parameters, offset, length, reset, all_times, all_values)
