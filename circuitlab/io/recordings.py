"""Multi-channel recordings: CSV and NumPy files, checked before use.

Formats
-------
CSV
    A header line is required; its first column must be ``time_s`` (seconds),
    the others are one column per channel (their header names are the
    channel names).  Comma separated, one sample per line; blank lines are
    ignored.
``.npy``
    A 2-D array of shape ``(n_samples, 1 + n_channels)``: column 0 is the time
    in s, like the CSV layout.  Channels are named ``ch1, ch2, ...``.
``.npz``
    A dict-like archive with a 1-D ``time_s`` array and either a 2-D
    ``signals`` array of shape ``(n_channels, n_samples)`` or one 1-D array
    per channel (named after its key, in archive order).

Checks (each a one-line :class:`~circuitlab.errors.CircuitlabError` naming the
file and the line or row):

* time not strictly increasing;
* irregular sampling: relative jitter ``max|dt - median(dt)| / median(dt)``
  above ``1e-3``;
* NaN or infinite values (column and line named);
* a sampling rate that differs from ``expected_fs`` by more than 0.5 %.

Irregular sampling and a rate mismatch are errors unless ``resample=True``,
in which case the recording is resampled explicitly and the returned
:attr:`Recording.notes` say how (the CLI prints them on stderr): an irregular
time base is first linearly interpolated onto a uniform grid at its mean
rate, then a rate mismatch is fixed with :func:`scipy.signal.resample_poly`
(polyphase, anti-aliased) at a rational approximation of the rate ratio.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from circuitlab.errors import CircuitlabError

__all__ = [
    "Recording",
    "read_recording",
    "JITTER_TOLERANCE",
    "FS_TOLERANCE",
]

#: Largest accepted relative sampling jitter ``max|dt - median| / median``.
JITTER_TOLERANCE = 1e-3
#: Largest accepted relative difference between the file's rate and the expected one.
FS_TOLERANCE = 5e-3


@dataclass(frozen=True)
class Recording:
    """A checked, uniformly sampled multi-channel recording.

    Attributes
    ----------
    time
        Sample times in s, shape ``(n_samples,)``.
    data
        Samples, shape ``(n_channels, n_samples)``.
    channel_names
        One name per channel.
    fs
        Sampling rate in Hz (``(n - 1) / (t[-1] - t[0])``).
    source
        File the recording came from.
    resampled
        Whether the samples were interpolated or resampled.
    notes
        What was done to the data (resampling), one sentence each.
    """

    time: np.ndarray
    data: np.ndarray
    channel_names: tuple[str, ...]
    fs: float
    source: str
    resampled: bool = False
    notes: tuple[str, ...] = ()

    @property
    def n_channels(self) -> int:
        """Number of channels."""
        return int(self.data.shape[0])

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.data.shape[1])


def _frozen(array: np.ndarray) -> np.ndarray:
    array = np.ascontiguousarray(array)
    array.setflags(write=False)
    return array


# --------------------------------------------------------------------------- CSV
def _read_csv(path: Path) -> tuple[np.ndarray, np.ndarray, tuple[str, ...], list[int]]:
    """Return time, data (C, N), channel names and the file line of every row."""
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise CircuitlabError("not a UTF-8 text file", source=source) from None
    lines = text.splitlines()
    header_index = next((i for i, line in enumerate(lines) if line.strip()), None)
    if header_index is None:
        raise CircuitlabError("empty file: a header 'time_s,<channel>,...' is required", source=source)
    header = [name.strip() for name in lines[header_index].split(",")]
    if header[0] != "time_s":
        raise CircuitlabError(
            f"the first column must be 'time_s' (a header line is required), got {header[0]!r}",
            source=source,
            line=header_index + 1,
        )
    if len(header) < 2:
        raise CircuitlabError("no channel columns after 'time_s'", source=source, line=header_index + 1)
    if any(not name for name in header) or len(set(header)) != len(header):
        raise CircuitlabError(
            "column names must be non-empty and distinct", source=source, line=header_index + 1
        )
    numbers = [i + 1 for i in range(header_index + 1, len(lines)) if lines[i].strip()]
    rows = [lines[n - 1] for n in numbers]
    if len(rows) < 2:
        raise CircuitlabError("at least two samples are needed", source=source)
    width = len(header)
    try:
        table = np.loadtxt(rows, delimiter=",", dtype=np.float64, ndmin=2, comments=None)
        if table.shape[1] != width:
            raise ValueError
    except ValueError:
        # locate the first bad line for a precise message
        for number, row in zip(numbers, rows):
            fields = row.split(",")
            if len(fields) != width:
                raise CircuitlabError(
                    f"{len(fields)} fields where the header has {width}",
                    source=source,
                    line=number,
                ) from None
            for name, field in zip(header, fields):
                try:
                    float(field)
                except ValueError:
                    raise CircuitlabError(
                        f"column {name}: {field.strip()!r} is not a number",
                        source=source,
                        line=number,
                    ) from None
        raise CircuitlabError("cannot parse the file as numbers", source=source) from None
    return table[:, 0].copy(), np.ascontiguousarray(table[:, 1:].T), tuple(header[1:]), numbers


# --------------------------------------------------------------------------- NumPy
def _read_numpy(path: Path) -> tuple[np.ndarray, np.ndarray, tuple[str, ...], None]:
    source = str(path)
    try:
        loaded = np.load(path, allow_pickle=False)
    except (ValueError, OSError) as error:
        raise CircuitlabError(f"cannot read NumPy file: {error}", source=source) from None
    if isinstance(loaded, np.ndarray):
        array = loaded
        if array.ndim != 2 or array.shape[1] < 2:
            raise CircuitlabError(
                "a .npy recording must be a 2-D array (n_samples, 1 + n_channels) with the time "
                f"in column 0, got shape {array.shape}",
                source=source,
            )
        names = tuple(f"ch{i + 1}" for i in range(array.shape[1] - 1))
        return (
            np.asarray(array[:, 0], dtype=float),
            np.ascontiguousarray(np.asarray(array[:, 1:], dtype=float).T),
            names,
            None,
        )
    with loaded as archive:
        keys = list(archive.keys())
        if "time_s" not in keys:
            raise CircuitlabError(
                f"a .npz recording needs a 'time_s' array (found: {', '.join(keys) or 'nothing'})",
                source=source,
            )
        time = np.asarray(archive["time_s"], dtype=float)
        if time.ndim != 1:
            raise CircuitlabError(f"'time_s' must be 1-D, got shape {time.shape}", source=source)
        if "signals" in keys:
            data = np.asarray(archive["signals"], dtype=float)
            if data.ndim != 2 or data.shape[1] != time.size:
                raise CircuitlabError(
                    f"'signals' must have shape (n_channels, {time.size}), got {data.shape}",
                    source=source,
                )
            names = tuple(f"ch{i + 1}" for i in range(data.shape[0]))
        else:
            channel_keys = [k for k in keys if k != "time_s"]
            if not channel_keys:
                raise CircuitlabError("no channel arrays besides 'time_s'", source=source)
            columns = []
            for key in channel_keys:
                column = np.asarray(archive[key], dtype=float)
                if column.shape != time.shape:
                    raise CircuitlabError(
                        f"channel {key!r} has shape {column.shape}, 'time_s' has {time.shape}",
                        source=source,
                    )
                columns.append(column)
            data = np.stack(columns)
            names = tuple(channel_keys)
    return time, np.ascontiguousarray(data), names, None


# --------------------------------------------------------------------------- checks
def _where(numbers: list[int] | None, index: int) -> dict[str, Any]:
    if numbers is not None:
        return {"line": numbers[index]}
    return {}


def _row_text(numbers: list[int] | None, index: int) -> str:
    return "" if numbers is not None else f"row {index}: "


def _resample_uniform(time: np.ndarray, data: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    n = int(math.floor((time[-1] - time[0]) * fs + 1e-9)) + 1
    grid = time[0] + np.arange(n) / fs
    values = np.stack([np.interp(grid, time, row) for row in data])
    return grid, values


def read_recording(
    path: str | os.PathLike[str],
    *,
    expected_fs: float | None = None,
    resample: bool = False,
    jitter_tolerance: float = JITTER_TOLERANCE,
    fs_tolerance: float = FS_TOLERANCE,
) -> Recording:
    """Read and check a recording (CSV, ``.npy`` or ``.npz``).

    Parameters
    ----------
    path
        File to read; the format follows the extension (``.csv``/``.txt``,
        ``.npy``, ``.npz``).
    expected_fs
        Sampling rate the processing expects (e.g. the preset's), in Hz.
    resample
        Fix irregular sampling and a rate mismatch by resampling (reported in
        :attr:`Recording.notes`) instead of refusing the file.
    jitter_tolerance
        Largest accepted relative jitter of the sampling period.
    fs_tolerance
        Largest accepted relative difference from ``expected_fs``.

    Returns
    -------
    Recording

    Raises
    ------
    circuitlab.errors.CircuitlabError
        For a missing header, unparsable values, non-finite values,
        non-monotonic time, irregular sampling or a rate mismatch (the last
        two unless ``resample``), with the file and line (CSV) or row (NumPy).
    FileNotFoundError
        If ``path`` does not exist.
    """
    file = Path(path)
    source = str(file)
    if not file.exists():
        raise FileNotFoundError(2, "no such file", source)
    if file.is_dir():
        raise CircuitlabError("is a folder, not a recording file", source=source)
    suffix = file.suffix.lower()
    if suffix in (".npy", ".npz"):
        time, data, names, numbers = _read_numpy(file)
    else:
        time, data, names, numbers = _read_csv(file)
    if time.size < 2:
        raise CircuitlabError("at least two samples are needed", source=source)
    if data.shape[0] < 1:
        raise CircuitlabError("no channels", source=source)
    # non-finite values
    bad_time = ~np.isfinite(time)
    if bad_time.any():
        index = int(np.flatnonzero(bad_time)[0])
        raise CircuitlabError(
            f"{_row_text(numbers, index)}time_s is {float(time[index])!r}, not a finite number",
            source=source,
            **_where(numbers, index),
        )
    finite = np.isfinite(data)
    if not finite.all():
        sample_bad = ~finite.all(axis=0)
        index = int(np.flatnonzero(sample_bad)[0])
        channel = int(np.flatnonzero(~finite[:, index])[0])
        raise CircuitlabError(
            f"{_row_text(numbers, index)}column {names[channel]} is {float(data[channel, index])!r}; "
            "NaN and infinite values are not accepted (clean or interpolate the recording)",
            source=source,
            **_where(numbers, index),
        )
    # monotonic time
    steps = np.diff(time)
    if not (steps > 0).all():
        index = int(np.flatnonzero(steps <= 0)[0]) + 1
        raise CircuitlabError(
            f"{_row_text(numbers, index)}time_s = {float(time[index])!r} s does not increase "
            f"(previous sample {float(time[index - 1])!r} s)",
            source=source,
            **_where(numbers, index),
        )
    notes: list[str] = []
    resampled = False
    median = float(np.median(steps))
    deviation = np.abs(steps - median) / median
    worst = int(np.argmax(deviation))
    jitter = float(deviation[worst])
    if jitter > jitter_tolerance:
        if not resample:
            raise CircuitlabError(
                f"{_row_text(numbers, worst + 1)}irregular sampling: the time step there is "
                f"{steps[worst]:.6g} s against a median of {median:.6g} s (relative jitter "
                f"{jitter:.3g} > {jitter_tolerance:g}); resample explicitly (resample=True, "
                "CLI --resample)",
                source=source,
                **_where(numbers, worst + 1),
            )
        mean_fs = (time.size - 1) / (time[-1] - time[0])
        time, data = _resample_uniform(time, data, mean_fs)
        resampled = True
        notes.append(
            f"{source}: irregular sampling (relative jitter {jitter:.3g}) linearly interpolated "
            f"onto a uniform grid at the mean rate {mean_fs:.6g} Hz ({time.size} samples)"
        )
    fs = float((time.size - 1) / (time[-1] - time[0]))
    if expected_fs is not None:
        expected = float(expected_fs)
        mismatch = abs(fs - expected) / expected
        if mismatch > fs_tolerance:
            if not resample:
                raise CircuitlabError(
                    f"sampling rate {fs:.6g} Hz differs from the expected {expected:g} Hz by "
                    f"{100 * mismatch:.3g} % (> {100 * fs_tolerance:g} %); set the rate to the "
                    f"file's (CLI --fs {fs:.6g}) or resample explicitly (resample=True, CLI --resample)",
                    source=source,
                )
            from scipy.signal import resample_poly

            ratio = Fraction(expected / fs).limit_denominator(1000)
            up, down = ratio.numerator, ratio.denominator
            file_fs = fs
            data = resample_poly(data, up, down, axis=1)
            time = time[0] + np.arange(data.shape[1]) / expected
            fs = expected
            resampled = True
            notes.append(
                f"{source}: resampled from {file_fs:.6g} Hz to {expected:g} Hz with "
                f"scipy.signal.resample_poly (up {up}, down {down}; anti-aliased), "
                f"{data.shape[1]} samples"
            )
    return Recording(
        time=_frozen(np.asarray(time, dtype=float)),
        data=_frozen(np.asarray(data, dtype=float)),
        channel_names=names,
        fs=fs,
        source=source,
        resampled=resampled,
        notes=tuple(notes),
    )
