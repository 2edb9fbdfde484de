"""Multi-channel recordings: CSV and NumPy files, checked before use.

CSV (``time_s`` then one column per channel), ``.npy`` ``(n_samples, 1 + n_channels)`` and
``.npz``; sizes, headers, monotonic and regular time, finite values and the sampling rate are
checked before any data is loaded, and resampling happens only when asked for
(``resample=True``, said in :attr:`Recording.notes`).  The formats and each check:
docs/recordings.md.
"""

from __future__ import annotations

import io
import math
import os
import tokenize
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from circuitlab.budgets import format_bytes, require_memory
from circuitlab.data_classes import dataclass
from circuitlab.errors import CircuitlabError
from circuitlab.io.inputs import read_input_bytes, read_input_text

__all__ = [
    "Recording",
    "read_recording",
    "JITTER_TOLERANCE",
    "FS_TOLERANCE",
]

#: Largest accepted deviation of a step from the fitted period (and of a sample from the
#: fitted grid), relative to the period, on top of the timestamps' printed resolution.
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
        Sampling rate in Hz: of the uniform grid fitted to the time column by
        least squares (``t = t0 + k / fs``), or the rate resampled to.
    source
        File the recording came from.
    resampled
        Whether the samples were interpolated or resampled.
    notes
        What was done to the data (resampling) or noticed about it (rounded
        timestamps, a rate that differs from the expected one), one sentence
        each.
    source_time
        The file's own sample times when the data were resampled (``time``
        is then the resampled grid), else None.
    """

    time: np.ndarray
    data: np.ndarray
    channel_names: tuple[str, ...]
    fs: float
    source: str
    resampled: bool = False
    notes: tuple[str, ...] = ()
    source_time: np.ndarray | None = None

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
def _read_csv(
    path: Path,
) -> tuple[np.ndarray, np.ndarray, tuple[str, ...], list[int], list[str]]:
    """Return time, data (C, N), channel names, the file line and the text of every row."""
    source = str(path)
    text = read_input_text(path, what="recording", encoding="utf-8-sig")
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
    return (
        table[:, 0].copy(), np.ascontiguousarray(table[:, 1:].T), tuple(header[1:]), numbers, rows
    )


# --------------------------------------------------------------------------- NumPy
#: copies of a loaded array held at once: the array, its float time and channel copies
_LOAD_COPIES = 3


def _npy_header(stream: io.BufferedIOBase, size: int, source: str, member: str = "") -> tuple[tuple[int, ...], np.dtype]:
    """Shape and dtype from a ``.npy`` header, checked against the bytes that follow it.

    A header is a few hundred bytes of text; it may claim any shape.  The data
    after it must be exactly ``prod(shape) * itemsize`` bytes, and the array
    (converted to float, ``_LOAD_COPIES`` times) must fit the memory budget,
    both checked before a byte of data is read.
    """
    from numpy.lib import format as npy_format

    where = f"{member}: " if member else ""
    try:
        version = npy_format.read_magic(stream)
        if version == (1, 0):
            shape, fortran, dtype = npy_format.read_array_header_1_0(stream)
        elif version in ((2, 0), (3, 0)):
            shape, fortran, dtype = npy_format.read_array_header_2_0(stream)
        else:
            raise ValueError(f"unsupported .npy format version {version}")
    except (ValueError, OSError, SyntaxError, TypeError, KeyError, EOFError, tokenize.TokenError) as error:
        # numpy parses the header's dict literal with tokenize and ast: any of these is a bad header
        message = " ".join(str(error).split())[:200]
        raise CircuitlabError(f"{where}not a NumPy array file ({message})", source=source) from None
    if dtype.hasobject or dtype.fields is not None or dtype.kind not in "biuf":
        raise CircuitlabError(f"{where}a recording holds real numbers, got dtype {dtype.str!r}", source=source)
    if any(extent < 0 for extent in shape):
        raise CircuitlabError(f"{where}the header claims a negative dimension {tuple(shape)}", source=source)
    elements = math.prod(float(extent) for extent in shape)
    expected = elements * dtype.itemsize
    available = size - stream.tell()
    if expected != available:
        raise CircuitlabError(
            f"{where}the header claims shape {tuple(shape)} of {dtype.str} ({format_bytes(expected)}) "
            f"but {format_bytes(max(available, 0))} of data follow it (truncated or corrupt file)",
            source=source)
    require_memory(elements * 8.0 * _LOAD_COPIES, f"{where}loading the recording of shape {tuple(shape)}",
                   source=source)
    return tuple(int(extent) for extent in shape), dtype


def _load_npy(data: bytes, source: str) -> np.ndarray:
    stream = io.BytesIO(data)
    _npy_header(stream, len(data), source)
    stream.seek(0)
    return np.load(stream, allow_pickle=False)


class _Archive:
    """The arrays of a ``.npz`` archive, each header checked before it is decompressed."""

    def __init__(self, data: bytes, source: str) -> None:
        import zipfile

        try:
            self.zip = zipfile.ZipFile(io.BytesIO(data))
            members = self.zip.infolist()
        except (zipfile.BadZipFile, OSError, ValueError, EOFError) as error:
            raise CircuitlabError(f"not a NumPy .npz archive ({error})", source=source) from None
        self.source = source
        self.members = {m.filename[:-4] if m.filename.endswith(".npy") else m.filename: m for m in members}
        claimed = sum(float(m.file_size) for m in members)
        require_memory(claimed * _LOAD_COPIES, "loading the archive's arrays", source=source)

    def keys(self) -> list[str]:
        return list(self.members)

    def __getitem__(self, key: str) -> np.ndarray:
        import zipfile

        member = self.members[key]
        try:
            with self.zip.open(member) as stream:
                _npy_header(stream, member.file_size, self.source, member=key)
            with self.zip.open(member) as stream:
                return np.load(io.BytesIO(stream.read(member.file_size + 1)), allow_pickle=False)
        except (zipfile.BadZipFile, OSError, ValueError, EOFError) as error:
            raise CircuitlabError(f"{key}: cannot read this array ({' '.join(str(error).split())[:200]})",
                                  source=self.source) from None


def _read_numpy(path: Path) -> tuple[np.ndarray, np.ndarray, tuple[str, ...], None, None]:
    source = str(path)
    data = read_input_bytes(path, what="recording")
    loaded: Any
    if path.suffix.lower() == ".npy":
        try:
            loaded = _load_npy(data, source)
        except (ValueError, OSError, EOFError) as error:
            raise CircuitlabError(f"cannot read NumPy file: {' '.join(str(error).split())[:200]}",
                                  source=source) from None
    else:
        loaded = _Archive(data, source)
    if isinstance(loaded, np.ndarray):
        array = loaded
        if array.ndim != 2 or array.shape[1] < 2 or array.shape[0] < 1:
            raise CircuitlabError(
                "a .npy recording must be a 2-D array (n_samples, 1 + n_channels) of at least two "
                f"samples with the time in column 0, got shape {array.shape}",
                source=source,
            )
        rows, columns = array.shape
        if columns > rows:
            # more channels than samples: almost surely (channels, samples)
            first_row = np.asarray(array[0], dtype=float)
            row_is_time = bool(np.all(np.diff(first_row) > 0))
            hint = (
                "row 0 increases like a time axis, so save the transpose "
                "(np.save(path, array.T))"
                if row_is_time
                else "if it holds channels only, add the time as column 0: "
                "np.save(path, np.column_stack([time_s, array.T]))"
            )
            raise CircuitlabError(
                f"a .npy recording must be (n_samples, 1 + n_channels) with the time in column 0; "
                f"shape {array.shape} has more columns than rows and looks transposed "
                f"((channels, samples)): {hint}",
                source=source,
            )
        names = tuple(f"ch{i + 1}" for i in range(array.shape[1] - 1))
        return (
            np.asarray(array[:, 0], dtype=float),
            np.ascontiguousarray(np.asarray(array[:, 1:], dtype=float).T),
            names,
            None,
            None,
        )
    # the archive's arrays are read one by one, each header checked first
    archive = loaded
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
    return time, np.ascontiguousarray(data), names, None, None


# --------------------------------------------------------------------------- checks
def _where(numbers: list[int] | None, index: int) -> dict[str, Any]:
    if numbers is not None:
        return {"line": numbers[index]}
    return {}


def _row_text(numbers: list[int] | None, index: int) -> str:
    return "" if numbers is not None else f"row {index}: "


def _printed_resolution(rows: list[str] | None, time: np.ndarray) -> np.ndarray:
    """Half a unit of the last printed digit of every time field (0 for binary files).

    A field's own last digit bounds its rounding error, but ``%g`` drops
    trailing zeros (``1.5`` may stand for ``1.50000``), so the bound is
    tightened to the larger of two readings of the whole column: a fixed
    number of decimals (the most any field shows) and a fixed number of
    significant digits (the most any field shows).  Whichever way the file
    was written, the true rounding error stays within the result.  A few
    ulps are added for the decimal-to-binary conversion.
    """
    floor = 4.0 * np.finfo(float).eps * np.abs(time)
    if rows is None:
        return floor
    n = time.size
    field_exponent = np.empty(n)  # exponent of the last printed digit
    significant = np.empty(n)
    for i, row in enumerate(rows):
        field = row.split(",", 1)[0].strip().lower()
        mantissa, _, exponent = field.partition("e")
        mantissa = mantissa.lstrip("+-")
        whole, _, fraction = mantissa.partition(".")
        try:
            power = int(exponent) if exponent else 0
        except ValueError:  # inf/nan are refused elsewhere
            power = 0
        field_exponent[i] = power - len(fraction)
        significant[i] = len((whole + fraction).lstrip("0"))
    own = 0.5 * 10.0 ** field_exponent
    fixed_decimals = 0.5 * 10.0 ** float(field_exponent.min())
    digits = float(significant.max())
    magnitude = np.floor(np.log10(np.where(time != 0.0, np.abs(time), 1.0)))
    fixed_significant = np.where(time != 0.0, 0.5 * 10.0 ** (magnitude - digits + 1.0), 0.0)
    return np.minimum(own, np.maximum(fixed_decimals, fixed_significant)) + floor


def _fit_grid(time: np.ndarray) -> tuple[float, float, np.ndarray]:
    """Least-squares uniform grid ``t0 + k * period``: (t0, period, residuals)."""
    k = np.arange(time.size, dtype=float)
    k_mean = float(k.mean())
    t_mean = float(time.mean())
    centred = k - k_mean
    period = float(np.dot(centred, time - t_mean) / np.dot(centred, centred))
    t0 = t_mean - period * k_mean
    return t0, period, time - (t0 + k * period)


def _resample_uniform(time: np.ndarray, data: np.ndarray, fs: float, source: str) -> tuple[np.ndarray, np.ndarray]:
    # + 1e-9: a record of a whole number of periods keeps its last sample despite float rounding
    count = math.floor((time[-1] - time[0]) * fs + 1e-9) + 1.0
    require_memory(count * (data.shape[0] + 1) * 8.0 * 2, f"interpolating onto {count:.3g} samples at "
                   f"{fs:.6g} Hz", source=source)
    n = int(count)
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

    Raises
    ------
    circuitlab.errors.CircuitlabError
        For a missing header, unparsable values, non-finite values,
        non-monotonic time, irregular sampling or a rate mismatch (the last
        two unless ``resample``), with the file and line (CSV) or row (NumPy).
    FileNotFoundError
        If ``path`` does not exist.
    circuitlab.budgets.BudgetError
        For a file over the ``input_bytes`` budget, or an array, interpolation or
        resampling over the ``memory`` budget (checked before allocating).
    """
    file = Path(path)
    source = str(file)
    if not file.exists():
        raise FileNotFoundError(2, "no such file", source)
    if file.is_dir():
        raise CircuitlabError("is a folder, not a recording file", source=source)
    suffix = file.suffix.lower()
    if suffix in (".npy", ".npz"):
        time, data, names, numbers, rows = _read_numpy(file)
    else:
        time, data, names, numbers, rows = _read_csv(file)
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
    source_time = time
    t0, period, residual = _fit_grid(time)
    # the allowance for printed rounding is only computed when needed
    limit = jitter_tolerance * period
    quantum: np.ndarray | None = None
    step_excess = np.abs(steps - period) - limit
    residual_excess = np.abs(residual) - limit
    if step_excess.max() > 0.0 or residual_excess.max() > 0.0:
        quantum = _printed_resolution(rows, time)
        step_excess = step_excess - (quantum[1:] + quantum[:-1])
        # the fitted line itself carries the rounding: a margin of its uncertainty
        fit_margin = 2.0 * math.sqrt(3.0) * float(quantum.max()) / math.sqrt(time.size)
        residual_excess = residual_excess - quantum - fit_margin
    irregular = None
    if step_excess.max() > 0.0:
        worst = int(np.argmax(step_excess))
        jitter = abs(float(steps[worst]) - period) / period
        allowance = ""
        if quantum is not None and float(quantum[worst + 1] + quantum[worst]) > 1e-12 * period:
            allowance = (f" plus {float(quantum[worst + 1] + quantum[worst]):.3g} s for the "
                         "timestamps' printed resolution")
        irregular = (
            worst + 1,
            f"the time step there is {steps[worst]:.6g} s against a fitted period of "
            f"{period:.6g} s (relative jitter {jitter:.3g} > {jitter_tolerance:g}{allowance})",
            jitter,
        )
    elif residual_excess.max() > 0.0:
        worst = int(np.argmax(residual_excess))
        deviation = abs(float(residual[worst])) / period
        assert quantum is not None
        irregular = (
            worst,
            f"time_s = {float(time[worst])!r} s is {float(residual[worst]):.3g} s "
            f"({deviation:.3g} of a period) off the uniform grid fitted to the whole file "
            f"(fs = {1.0 / period:.8g} Hz), more than {jitter_tolerance:g} of a period plus the "
            f"timestamps' printed resolution {float(quantum[worst]):.3g} s (drifting clock?)",
            deviation,
        )
    if irregular is not None:
        index, detail, jitter = irregular
        if not resample:
            raise CircuitlabError(
                f"{_row_text(numbers, index)}irregular sampling: {detail}; resample explicitly "
                "(resample=True, CLI --resample)",
                source=source,
                **_where(numbers, index),
            )
        fitted_fs = 1.0 / period
        time, data = _resample_uniform(time, data, fitted_fs, source)
        resampled = True
        notes.append(
            f"{source}: irregular sampling (relative jitter {jitter:.3g}) linearly interpolated "
            f"onto a uniform grid at the fitted rate {fitted_fs:.8g} Hz ({time.size} samples)"
        )
        fs = fitted_fs
        rate_uncertainty = 0.0
    else:
        fs = 1.0 / period
        duration = float(time[-1] - time[0])
        worst_quantum = float(quantum.max()) if quantum is not None else 0.0
        # relative precision of the fitted rate (rounded timestamps blur it)
        rate_uncertainty = 4.0 * worst_quantum / duration + 1e-9
        if quantum is not None:
            notes.append(
                f"{source}: timestamps are rounded (printed resolution up to "
                f"±{worst_quantum:.3g} s); they fit a uniform grid at fs = {fs:.8g} Hz "
                f"(largest residual {float(np.abs(residual).max()):.3g} s, "
                f"{float(np.abs(residual).max()) / period:.3g} of a period)"
            )
    if expected_fs is not None:
        expected = float(expected_fs)
        mismatch = abs(fs - expected) / expected
        if mismatch > fs_tolerance and not resample:
            raise CircuitlabError(
                f"sampling rate {fs:.6g} Hz differs from the expected {expected:g} Hz by "
                f"{100 * mismatch:.3g} % (> {100 * fs_tolerance:g} %); set the rate to the "
                f"file's (CLI --fs {fs:.6g}) or resample explicitly (resample=True, CLI --resample)",
                source=source,
            )
        if mismatch > rate_uncertainty and not resample:
            notes.append(
                f"{source}: the file's rate {fs:.8g} Hz differs from the expected {expected:g} Hz "
                f"by {100 * mismatch:.3g} % (within the {100 * fs_tolerance:g} % tolerance); "
                f"processed as if sampled at {expected:g} Hz, so filter corners and windows are "
                f"off by that much (resample explicitly with resample=True, CLI --resample, or "
                f"set CLI --fs {fs:.8g})"
            )
        elif mismatch > rate_uncertainty:
            from scipy.signal import resample_poly

            ratio = Fraction(expected / fs).limit_denominator(1000)
            up, down = ratio.numerator, ratio.denominator
            file_fs = fs
            if up == down:
                notes.append(
                    f"{source}: the rate {file_fs:.8g} Hz differs from the expected {expected:g} Hz "
                    f"by only {1e6 * mismatch:.3g} ppm, less than resample_poly with down <= 1000 "
                    f"can represent; processed as if sampled at {expected:g} Hz"
                )
            if up == down and not resampled:
                pass  # nothing changed: keep the file's times and fitted rate
            elif up == down:
                time = time[0] + np.arange(data.shape[1]) / expected
                fs = expected
            else:
                # the output, the polyphase filter (about 20 taps per phase) and their work arrays
                require_memory((data.shape[1] * up / down * data.shape[0] * 3 + 20.0 * max(up, down)) * 8,
                               f"resampling from {fs:.6g} Hz to {expected:g} Hz (up {up}, down {down})",
                               source=source)
                data = resample_poly(data, up, down, axis=1)
                residual_ppm = 1e6 * abs(file_fs * up / down - expected) / expected
                notes.append(
                    f"{source}: resampled from {file_fs:.8g} Hz to {expected:g} Hz with "
                    f"scipy.signal.resample_poly (up {up}, down {down}; anti-aliased; ratio "
                    f"error {residual_ppm:.2g} ppm), {data.shape[1]} samples"
                )
                time = time[0] + np.arange(data.shape[1]) / expected
                fs = expected
                resampled = True
        elif resampled:
            # an irregular file already interpolated at (practically) the expected rate
            time = time[0] + np.arange(data.shape[1]) / expected
            fs = expected
    return Recording(
        time=_frozen(np.asarray(time, dtype=float)),
        data=_frozen(np.asarray(data, dtype=float)),
        channel_names=names,
        fs=fs,
        source=source,
        resampled=resampled,
        notes=tuple(notes),
        source_time=_frozen(np.asarray(source_time, dtype=float)) if resampled else None,
    )
