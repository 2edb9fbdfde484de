"""Report figures drawn on :class:`matplotlib.figure.Figure` objects.

No pyplot state is used, so the functions work under any backend (and
headless, with the Agg canvas attached here); every function returns the
:class:`~matplotlib.figure.Figure`, which :func:`figure_bytes` encodes as PNG
or SVG and :func:`save_figure` writes atomically.

Figures
-------
* :func:`bode_figure` — magnitude and phase, the −3 dB points marked and the
  specification limits drawn (:class:`SpecLimit`).
* :func:`family_figure` — a family of responses over one element value
  (thesis Fig. 4.16 for R4), optionally with the op-amp open-loop line.
* :func:`gbw_figure` — the op-amp open-loop gain ``A0/(1 + j f/fp)`` with
  ``fp = GBW/A0`` against the noise gain (closed-loop gain seen by the
  op-amp) of every stage; their crossing is the stage's closed-loop bandwidth.
* :func:`rw_family_figure` — ``Vout(F)`` for several bridge resistances
  (thesis Fig. 2.10) from a :class:`~circuitlab.explore.RwExploration`.
* :func:`curve_family_figure` — any family of curves ``y(x)``.
* :func:`histogram_figure` — Monte Carlo samples with limits.
* :func:`transient_figure` — node voltages against time (e.g. the envelope
  response to a burst), with optional sample instants.
* :func:`noise_density_figure` — a noise density and its largest contributors
  on log-log axes, optionally with the band of interest shaded.
* :func:`decisions_figure` — 0/1 decisions (slip groups and the final one) as stacked steps.
* :func:`range_bars_figure` — one horizontal bar per row from its low to its high value
  (sensitivities, worst-case contributions and ranges, yields per channel).
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from circuitlab.data_classes import dataclass
from circuitlab.errors import CircuitlabError
from circuitlab.halfpower import HALF_POWER_DB, half_power_points

__all__ = [
    "samples_scatter_figure",
    "SpecLimit",
    "StageGain",
    "new_figure",
    "figure_bytes",
    "save_figure",
    "level_crossings",
    "minus_3db_points",
    "open_loop_gain",
    "bode_figure",
    "family_figure",
    "gbw_figure",
    "rw_family_figure",
    "curve_family_figure",
    "histogram_figure",
    "transient_figure",
    "noise_density_figure",
    "range_bars_figure",
    "decisions_figure",
]

_MINUS_3DB = -HALF_POWER_DB  # -3.0103 dB (circuitlab.halfpower)
_LIMIT_COLOR = "#c0392b"
_BAND_COLOR = "#2e86c1"


@dataclass(frozen=True)
class SpecLimit:
    """A specification limit to draw on a frequency-response figure.

    Attributes
    ----------
    label
        Legend text (``"fc1 1060 Hz ± 2%"``).
    kind
        ``"frequency"`` (accepted band of a corner frequency, shaded
        vertically, with the target as a dashed line), ``"gain_db"``
        (accepted magnitude band: an error bar at ``at_hz``, or a horizontal
        band across the plot when ``at_hz`` is ``None``), ``"band"`` (band of
        interest, lightly shaded) or ``"line"`` (a vertical line at ``target``,
        e.g. the Nyquist frequency).
    low, high
        Bounds (Hz or dB); ``None`` is unbounded.
    target
        Nominal value (Hz or dB) or ``None``.
    at_hz
        Frequency of a ``gain_db`` limit.
    """

    label: str
    kind: str
    low: float | None = None
    high: float | None = None
    target: float | None = None
    at_hz: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("frequency", "gain_db", "band", "line"):
            raise CircuitlabError(f"unknown limit kind {self.kind!r} (frequency, gain_db, band, line)")


@dataclass(frozen=True)
class StageGain:
    """The noise gain of one op-amp stage for :func:`gbw_figure`.

    Attributes
    ----------
    name
        Op-amp designator (``"X1"``).
    frequency
        Frequencies, Hz.
    noise_gain
        Complex noise gain ``1/β(f)`` (ideal op-amp), same length.
    a0, gbw
        Open-loop DC gain (V/V) and gain-bandwidth product (Hz) of its model.
    """

    name: str
    frequency: np.ndarray
    noise_gain: np.ndarray
    a0: float
    gbw: float

    @property
    def closed_loop_bandwidth(self) -> float:
        """Highest frequency where the open-loop gain meets the noise gain (Hz, ``nan`` if none), as in :func:`gbw_figure`.

        Where :func:`gbw_figure`'s curves meet (the ``gbw`` check's differs: docs/reports.md).
        """
        open_loop = np.abs(open_loop_gain(self.frequency, self.a0, self.gbw))
        difference = 20 * np.log10(open_loop) - 20 * np.log10(np.abs(self.noise_gain))
        crossings = level_crossings(self.frequency, difference, 0.0)
        return float(crossings[-1]) if crossings.size else float("nan")


# ---------------------------------------------------------------------------
# Figure plumbing
# ---------------------------------------------------------------------------


def new_figure(*, rows: int = 1, columns: int = 1, size: tuple[float, float] = (7.5, 4.5),
               sharex: bool = False, height_ratios: Sequence[float] | None = None) -> tuple[Any, Any]:
    """A new :class:`~matplotlib.figure.Figure` (Agg canvas, constrained layout) and its axes.

    Parameters
    ----------
    rows, columns, sharex, size, height_ratios
        Grid of axes (squeezed as by ``pyplot.subplots``: one Axes for 1×1), sharing x or not;
        size in inches ``(width, height)``; relative heights of the rows (default equal).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(figure)
    gridspec = {"height_ratios": list(height_ratios)} if height_ratios is not None else None
    axes = figure.subplots(rows, columns, sharex=sharex, gridspec_kw=gridspec)
    return figure, axes


def legend_outside(figure: Any, axes: Sequence[Any], *, title: str | None = None, columns: int = 2) -> Any:
    """One legend for ``axes``, below them and outside every axes, so it never covers data.

    ``None`` when nothing is labelled.

    Parameters
    ----------
    figure
        The figure (built with :func:`new_figure`: constrained layout).
    axes
        Axes whose labelled artists are collected, in this order.
    title
        Legend title.
    columns
        Number of legend columns.
    """
    handles, labels = [], []
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            if label not in labels:
                handles.append(handle)
                labels.append(label)
    if not handles:
        return None
    # as many columns as fit the figure's width (about 0.075 in per character at 8 pt), and the figure
    # grows by the legend's height so the axes keep theirs
    width, height = figure.get_size_inches()
    longest = max(len(label) for label in labels) + 4
    columns = max(1, min(columns, len(labels), int(width / (0.075 * longest))))
    lines = -(-len(labels) // columns) + (1 if title else 0)
    figure.set_size_inches(width, height + 0.19 * lines + 0.1)
    return figure.legend(handles, labels, loc="outside lower center", ncols=columns, fontsize=8,
                         title=title, title_fontsize=8, frameon=False)


def figure_bytes(figure: Any, format: str = "png", *, dpi: int = 110) -> bytes:
    """Encode ``figure`` as ``"png"`` or ``"svg"`` bytes (deterministic metadata).

    Parameters
    ----------
    figure
        A matplotlib figure; a constrained layout is computed once and then
        frozen, so encoding it in both formats lays it out only once.
    format
        ``"png"`` or ``"svg"``.
    dpi
        Resolution of the PNG (and of raster parts of an SVG).
    """
    format = format.lower()
    if format not in ("png", "svg"):
        raise CircuitlabError(f"unknown figure format {format!r} (png or svg)")
    engine = figure.get_layout_engine()
    if engine is not None and not getattr(figure, "_circuitlab_frozen", False):
        # lay the figure out once, then freeze it: saving PNG and SVG need not redo the layout
        figure.draw_without_rendering()
        figure.set_layout_engine("none")
        figure._circuitlab_frozen = True
    buffer = io.BytesIO()
    metadata = {"Software": "circuitlab"} if format == "png" else {"Date": None, "Creator": "circuitlab"}
    figure.savefig(buffer, format=format, dpi=dpi, metadata=metadata)
    return buffer.getvalue()


def save_figure(figure: Any, path: str | Path, *, dpi: int = 110, inputs: Sequence[Any] = ()) -> Path:
    """Write ``figure`` atomically as PNG or SVG (by the suffix) and return the path.

    Parameters
    ----------
    figure, path, dpi, inputs
        The figure; a ``.png``/``.svg`` file in an existing folder; its dpi; inputs never overwritten.
    """
    from circuitlab.io.files import atomic_write_bytes

    target = Path(path)
    suffix = target.suffix.lower().lstrip(".")
    if suffix not in ("png", "svg"):
        raise CircuitlabError(f"figure file must end in .png or .svg, got {target.name!r}", source=str(target))
    return atomic_write_bytes(target, figure_bytes(figure, suffix, dpi=dpi), inputs=inputs)


# ---------------------------------------------------------------------------
# Small numerics
# ---------------------------------------------------------------------------


def level_crossings(frequency: Any, values_db: Any, level_db: float) -> np.ndarray:
    """Frequencies, increasing, where ``values_db`` crosses ``level_db`` (interpolated in log-frequency).

    Parameters
    ----------
    frequency
        Increasing frequencies, Hz.
    values_db
        Magnitudes in dB at those frequencies (non-finite points are skipped).
    level_db
        The level.

    Examples
    --------
    >>> level_crossings([1.0, 10.0, 100.0], [0.0, -10.0, -20.0], -5.0).round(4)
    array([3.1623])
    """
    frequency = np.asarray(frequency, dtype=float)
    values = np.asarray(values_db, dtype=float) - level_db
    log_f = np.log10(frequency)
    found = []
    finite = np.isfinite(values)
    for k in np.nonzero(np.diff(np.signbit(values)) & finite[:-1] & finite[1:])[0]:
        v0, v1 = values[k], values[k + 1]
        t = v0 / (v0 - v1) if v0 != v1 else 0.0
        found.append(10 ** (log_f[k] + t * (log_f[k + 1] - log_f[k])))
    return np.array(found)


def minus_3db_points(frequency: Any, response: Any, *, reference_db: float | None = None,
                     dc_db: float = math.nan) -> np.ndarray:
    """−3 dB frequencies of a sampled response, interpolated between its samples, increasing.

    3.01 dB below ``reference_db``, else below the DC gain ``dc_db`` when the response passes DC,
    else below its peak (:mod:`circuitlab.halfpower`).  A sampled response knows neither its DC gain
    nor its values between samples: analysis results refine on the exact response
    (:meth:`circuitlab.analysis.ac.AcResult.half_power_points`).

    Parameters
    ----------
    frequency
        Increasing frequencies, Hz.
    response
        Complex (or real) response at those frequencies.
    reference_db
        Level the 3.01 dB are counted from.
    dc_db
        DC gain in dB, if known.

    Examples
    --------
    A first-order low-pass at 1 kHz sampled at 100 points per decade:

    >>> frequency = np.logspace(1, 5, 401)
    >>> minus_3db_points(frequency, 1 / (1 + 1j * frequency / 1000)).round(1)
    array([1000.1])
    """
    with np.errstate(divide="ignore"):
        magnitude_db = 20 * np.log10(np.abs(np.asarray(response)))
    return half_power_points(np.asarray(frequency, dtype=float), magnitude_db, dc_db=dc_db,
                             reference_db=reference_db).frequencies


def open_loop_gain(frequency: Any, a0: float, gbw: float) -> np.ndarray:
    """Single-pole open-loop gain ``A0/(1 + j f/fp)``, ``fp = GBW/A0``, complex, at each frequency.

    Parameters
    ----------
    frequency
        Frequencies, Hz.
    a0
        DC open-loop gain (> 0).
    gbw
        Gain-bandwidth product, Hz (> 0).

    Examples
    --------
    The TL074 (A0 = 2e5, GBW = 3 MHz) is 3 dB down at fp = 15 Hz:

    >>> round(float(abs(open_loop_gain([15.0], 2e5, 3e6)[0]) * 2**0.5))
    200000
    """
    if not (a0 > 0 and gbw > 0):
        raise CircuitlabError(f"open-loop gain needs A0 > 0 and GBW > 0 (got {a0!r}, {gbw!r})")
    return a0 / (1 + 1j * np.asarray(frequency, dtype=float) * a0 / gbw)


def _hz(value: float) -> str:
    from circuitlab.values import format_quantity

    return format_quantity(value, "Hz")  # the digits of the report's tables




def _frequency_label(value: float, _position: Any = None) -> str:
    if value <= 0:
        return ""
    for scale, prefix in ((1e9, "G"), (1e6, "M"), (1e3, "k"), (1.0, ""), (1e-3, "m")):
        # 0.1 % below the scale: a tick computed a rounding error below 1000 is labelled 1k
        if value >= scale * 0.999:
            return f"{value / scale:g}{prefix}"
    return f"{value:g}"


def _decorate_frequency_axes(axes: Sequence[Any]) -> None:
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    for ax in axes:
        ax.set_xscale("log")
        # minor grid at 2 and 5 per decade only: every tick costs drawing time
        ax.xaxis.set_minor_locator(LogLocator(base=10.0, subs=(2.0, 5.0)))
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.xaxis.set_major_formatter(FuncFormatter(_frequency_label))  # 1k, 10k, 1M: no mathtext
        ax.grid(True, which="major", alpha=0.35)
        ax.grid(True, which="minor", axis="x", alpha=0.15)


# ---------------------------------------------------------------------------
# Frequency-response figures
# ---------------------------------------------------------------------------


def _draw_limits(magnitude_ax: Any, phase_ax: Any | None, limits: Sequence[SpecLimit]) -> None:
    for index, limit in enumerate(limits):
        if limit.kind in ("frequency", "band"):
            low = limit.low if limit.low is not None else limit.target
            high = limit.high if limit.high is not None else limit.target
            if low is None or high is None:
                continue
            color = _LIMIT_COLOR if limit.kind == "frequency" else _BAND_COLOR
            alpha = 0.18 if limit.kind == "frequency" else 0.07
            for ax in (magnitude_ax, phase_ax):
                if ax is None:
                    continue
                ax.axvspan(low, high, color=color, alpha=alpha, lw=0,
                           label=limit.label if ax is magnitude_ax else None)
                if limit.kind == "frequency" and limit.target is not None:
                    ax.axvline(limit.target, color=color, lw=0.8, ls="--", alpha=0.8)
        elif limit.kind == "line" and limit.target is not None:
            for ax in (magnitude_ax, phase_ax):
                if ax is not None:
                    ax.axvline(limit.target, color="#7d3c98", lw=1.2, ls="-.",
                               label=limit.label if ax is magnitude_ax else None)
        elif limit.kind == "gain_db":
            if limit.at_hz is not None and (limit.low is None) != (limit.high is None):
                bound = limit.high if limit.high is not None else limit.low
                magnitude_ax.plot([limit.at_hz], [bound], "v" if limit.high is not None else "^", ms=9,
                                  color=_LIMIT_COLOR, label=limit.label, zorder=5)
                continue
            if limit.at_hz is not None:
                low = limit.low if limit.low is not None else limit.target
                high = limit.high if limit.high is not None else limit.target
                if low is None or high is None:
                    continue
                center = limit.target if limit.target is not None else 0.5 * (low + high)
                magnitude_ax.errorbar([limit.at_hz], [center], yerr=[[center - low], [high - center]],
                                      fmt="s", ms=4, color=_LIMIT_COLOR, capsize=5, lw=1.5, label=limit.label,
                                      zorder=5)
            else:
                if limit.low is not None and limit.high is not None:
                    magnitude_ax.axhspan(limit.low, limit.high, color=_LIMIT_COLOR, alpha=0.12, lw=0,
                                         label=limit.label)
                else:
                    bound = limit.low if limit.low is not None else limit.high
                    if bound is not None:
                        magnitude_ax.axhline(bound, color=_LIMIT_COLOR, lw=1.0, ls=":", label=limit.label)
        del index


def _phase_deg(response: np.ndarray, magnitude_db: np.ndarray, unwrap: bool) -> np.ndarray:
    """Phase in degrees: the principal value at the lowest frequency, unwrapped from there.

    One convention for every phase circuitlab plots or writes (the Bode and
    family figures, the report's ``bode.csv``, ``circuitlab sweep``'s plot
    and CSV): ``numpy.unwrap`` along frequency, which starts at the principal
    value (−180°, 180°] of the first point.  ``magnitude_db`` is unused (kept
    for the callers' signature).
    """
    del magnitude_db
    return np.degrees(np.unwrap(np.angle(response), axis=-1) if unwrap else np.angle(response))


def bode_figure(
    frequency: Any,
    response: Any,
    *,
    title: str = "",
    label: str | None = None,
    limits: Sequence[SpecLimit] = (),
    mark_minus_3db: bool = True,
    reference_db: float | None = None,
    unwrap: bool = True,
    reference: tuple[Any, str] | None = None,
    corners: Sequence[float] | None = None,
    size: tuple[float, float] = (8.0, 6.0),
) -> Any:
    """Bode magnitude and phase of one complex response with its −3 dB points and limits.

    Parameters
    ----------
    frequency, response
        Frequencies (Hz) and complex response of the same length.
    title, label
        Figure title and curve label.
    limits
        Specification limits to draw (see :class:`SpecLimit`).
    mark_minus_3db
        Mark and annotate every frequency where the magnitude crosses the
        peak (or ``reference_db``) minus 3.01 dB.
    reference_db
        Reference level of the −3 dB points; default the peak magnitude.
    unwrap
        Unwrap the phase along frequency, starting from its principal value
        (−180°, 180°] at the lowest frequency (the convention of ``circuitlab
        sweep`` and of the report's ``bode.csv``); ``False`` plots principal values.
    reference
        ``(response, label)`` of a second response drawn thin and dashed
        (e.g. the same circuit with ideal op-amps, against which limits
        measured with ideal op-amps are judged).
    corners
        The −3 dB frequencies to mark and quote (e.g. refined by bisection, as
        the caller's tables give them); default the crossings of the plotted grid.
    size
        Figure size in inches.
    """
    frequency = np.asarray(frequency, dtype=float)
    response = np.asarray(response, dtype=complex)
    if response.shape != frequency.shape:
        raise CircuitlabError("bode_figure needs one response with the frequency's length")
    figure, (magnitude_ax, phase_ax) = new_figure(rows=2, sharex=True, size=size, height_ratios=(3, 2))
    with np.errstate(divide="ignore"):
        magnitude_db = 20 * np.log10(np.abs(response))
    phase = _phase_deg(response, magnitude_db, unwrap)
    _draw_limits(magnitude_ax, phase_ax, limits)
    if reference is not None:
        other = np.asarray(reference[0], dtype=complex)
        with np.errstate(divide="ignore"):
            other_db = 20 * np.log10(np.abs(other))
        magnitude_ax.plot(frequency, other_db, color="#7f8c8d", lw=1.0, ls="--", label=reference[1])
        phase_ax.plot(frequency, _phase_deg(other, other_db, unwrap), color="#7f8c8d", lw=1.0, ls="--")
    magnitude_ax.plot(frequency, magnitude_db, color="black", lw=1.6, label=label or "|H|")
    phase_ax.plot(frequency, phase, color="black", lw=1.4)
    if mark_minus_3db:
        peak = float(np.nanmax(magnitude_db)) if reference_db is None else float(reference_db)
        level = peak + _MINUS_3DB
        points = level_crossings(frequency, magnitude_db, level) if corners is None else np.asarray(corners, float)
        magnitude_ax.axhline(level, color="#7f8c8d", lw=0.8, ls=":")
        # the values go into the legend (outside the axes), not next to the markers, where two
        # close corners or a limit marker would collide with them
        corners_text = ", ".join(_hz(point) for point in points)
        for k, point in enumerate(points):
            magnitude_ax.plot([point], [level], "o", color="#e67e22", ms=6, zorder=6,
                              label=f"−3 dB points: {corners_text}" if k == 0 else None)
            phase_value = float(np.interp(np.log10(point), np.log10(frequency), phase))
            phase_ax.plot([point], [phase_value], "o", color="#e67e22", ms=5, zorder=6)
            phase_ax.axvline(point, color="#e67e22", lw=0.6, ls=":")
    finite = magnitude_db[np.isfinite(magnitude_db)]
    if finite.size:
        top = float(finite.max())
        magnitude_ax.set_ylim(max(float(finite.min()), top - 140.0) - 5.0, top + 10.0)
    magnitude_ax.set_ylabel("magnitude (dB)")
    phase_ax.set_ylabel("phase (deg)")
    phase_ax.set_xlabel("frequency (Hz)")
    _decorate_frequency_axes((magnitude_ax, phase_ax))
    magnitude_ax.set_xlim(frequency[0], frequency[-1])
    legend_outside(figure, (magnitude_ax, phase_ax))
    if title:
        magnitude_ax.set_title(title)
    return figure


def family_figure(
    frequency: Any,
    responses: Any,
    labels: Sequence[str],
    *,
    title: str = "",
    parameter: str = "",
    open_loop: tuple[float, float] | None = None,
    highlight: int | None = None,
    size: tuple[float, float] = (8.0, 6.0),
) -> Any:
    """Magnitude and phase of a family of responses (rows of ``responses``).

    Parameters
    ----------
    frequency
        Frequencies, Hz, shape ``(n_freq,)``.
    responses
        Complex responses, shape ``(n_members, n_freq)`` (batch first).
    labels
        One legend label per member.
    title
        Figure title.
    parameter
        Name of the varied quantity (legend title).
    open_loop
        ``(A0, GBW)``: also draw the op-amp open-loop gain line, as thesis
        Fig. 4.16 does.
    highlight
        Index of the nominal member (drawn thicker, black).
    size
        Figure size in inches.
    """
    frequency = np.asarray(frequency, dtype=float)
    responses = np.atleast_2d(np.asarray(responses, dtype=complex))
    if responses.shape[-1] != frequency.size or responses.shape[0] != len(labels):
        raise CircuitlabError("family_figure: responses must be (len(labels), len(frequency))")
    figure, (magnitude_ax, phase_ax) = new_figure(rows=2, sharex=True, size=size, height_ratios=(3, 2))
    colors = _colors(len(labels))
    with np.errstate(divide="ignore"):
        magnitude = 20 * np.log10(np.abs(responses))
    phase = np.array([_phase_deg(row, row_db, True) for row, row_db in zip(responses, magnitude)])
    for k, label in enumerate(labels):
        nominal = highlight is not None and k == highlight
        style = {"color": "black" if nominal else colors[k], "lw": 2.2 if nominal else 1.3}
        magnitude_ax.plot(frequency, magnitude[k], label=label + (" (nominal)" if nominal else ""), **style)
        phase_ax.plot(frequency, phase[k], **style)
    if open_loop is not None:
        a0, gbw = open_loop
        magnitude_ax.plot(frequency, 20 * np.log10(np.abs(open_loop_gain(frequency, a0, gbw))), color="#7d3c98",
                          lw=1.4, ls="--", label=f"op-amp open loop (GBW {_hz(gbw)})")
    finite = magnitude[np.isfinite(magnitude)]
    if finite.size:
        top = float(finite.max())
        if open_loop is not None:
            top = max(top, 20 * math.log10(open_loop[0]))
        magnitude_ax.set_ylim(max(float(finite.min()), float(finite.max()) - 140.0) - 5.0, top + 8.0)
    magnitude_ax.set_ylabel("magnitude (dB)")
    phase_ax.set_ylabel("phase (deg)")
    phase_ax.set_xlabel("frequency (Hz)")
    _decorate_frequency_axes((magnitude_ax, phase_ax))
    magnitude_ax.set_xlim(frequency[0], frequency[-1])
    legend_outside(figure, (magnitude_ax, phase_ax), title=parameter or None, columns=3)
    if title:
        magnitude_ax.set_title(title)
    return figure


def gbw_figure(
    stages: Sequence[StageGain],
    *,
    overall: tuple[Any, Any] | None = None,
    band_hz: tuple[float, float] | None = None,
    title: str = "Op-amp open-loop gain against each stage's closed-loop gain",
    size: tuple[float, float] = (8.0, 5.0),
) -> Any:
    """Open-loop gain line of each op-amp model against the stages' noise gains.

    For every stage the open-loop gain ``|A0/(1 + j f/fp)|`` (``fp = GBW/A0``)
    and the noise gain ``|1/β(f)|`` are drawn; where they meet is the stage's
    closed-loop bandwidth (≈ GBW / noise gain), marked with its frequency
    (:attr:`StageGain.closed_loop_bandwidth`: the curve crossing, not the
    ``gbw`` check's GBW / in-band noise gain).
    ``overall`` = ``(frequency, response)`` also draws the whole transfer
    function as the thesis' Fig. 4.16 does; ``band_hz`` shades the band of
    interest.

    Parameters
    ----------
    stages
        One :class:`StageGain` per op-amp stage (model A0/GBW and noise gain).
    overall
        ``(frequency, response)`` of the whole chain, drawn too.
    band_hz
        ``(low, high)`` band of interest, shaded.
    title
        Figure title.
    size
        Figure size in inches.
    """
    figure, ax = new_figure(size=size)
    if band_hz is not None:
        ax.axvspan(band_hz[0], band_hz[1], color=_BAND_COLOR, alpha=0.08, lw=0,
                   label=f"band of interest {_hz(band_hz[0])} – {_hz(band_hz[1])}")
    # stages with the same model and the same noise gain (e.g. two buffers) share one curve and label
    groups: list[tuple[StageGain, list[str]]] = []
    for stage in stages:
        for first, names in groups:
            if (first.a0, first.gbw) == (stage.a0, stage.gbw) and first.frequency.shape == stage.frequency.shape \
                    and np.allclose(first.frequency, stage.frequency) \
                    and np.allclose(np.abs(first.noise_gain), np.abs(stage.noise_gain), rtol=1e-6):
                names.append(stage.name)
                break
        else:
            groups.append((stage, [stage.name]))
    colors = _colors(max(len(groups), 1))
    drawn_models: set[tuple[float, float]] = set()
    frequency_all: list[np.ndarray] = []
    for k, (stage, names) in enumerate(groups):
        name = ", ".join(names)
        frequency = np.asarray(stage.frequency, dtype=float)
        frequency_all.append(frequency)
        key = (float(stage.a0), float(stage.gbw))
        if key not in drawn_models:
            drawn_models.add(key)
            ax.plot(frequency, 20 * np.log10(np.abs(open_loop_gain(frequency, *key))), color="#7d3c98", lw=1.8,
                    label=f"open loop A0/(1+jf/fp): A0 = {key[0]:.3g}, GBW = {_hz(key[1])}")
        noise_db = 20 * np.log10(np.abs(stage.noise_gain))
        ax.plot(frequency, noise_db, color=colors[k], lw=1.5, ls="--", label=f"{name} noise gain 1/β")
        bandwidth = stage.closed_loop_bandwidth
        if math.isfinite(bandwidth):
            level = float(np.interp(np.log10(bandwidth), np.log10(frequency), noise_db))
            ax.plot([bandwidth], [level], "o", color=colors[k], ms=6, zorder=5,
                    label=f"{name}: |A| meets |1/β| at {_hz(bandwidth)}")  # in the legend: no collision
    if overall is not None:
        frequency, response = (np.asarray(overall[0], dtype=float), np.asarray(overall[1], dtype=complex))
        frequency_all.append(frequency)
        with np.errstate(divide="ignore"):
            ax.plot(frequency, 20 * np.log10(np.abs(response)), color="black", lw=1.6, label="|H| of the design")
    if frequency_all:
        low = min(float(f[0]) for f in frequency_all)
        high = max(float(f[-1]) for f in frequency_all)
        ax.set_xlim(low, high)
    top = max((20 * math.log10(s.a0) for s in stages), default=100.0)
    ax.set_ylim(-40.0, top + 10.0)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("gain (dB)")
    _decorate_frequency_axes((ax,))
    legend_outside(figure, (ax,))
    ax.set_title(title)
    return figure


# ---------------------------------------------------------------------------
# Other figures
# ---------------------------------------------------------------------------


def _colors(count: int) -> list[Any]:
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    if count <= 1:
        return [cmap(0.35)]
    return [cmap(0.05 + 0.85 * k / (count - 1)) for k in range(count)]


def curve_family_figure(
    x: Any,
    curves: Any,
    labels: Sequence[str],
    *,
    xlabel: str,
    ylabel: str,
    title: str = "",
    highlight: int | None = None,
    bands: Sequence[tuple[float, float, str]] = (),
    xscale: str = "linear",
    ax: Any = None,
    size: tuple[float, float] = (7.5, 4.8),
) -> Any:
    """A family of curves ``curves[k](x)`` with optional shaded x-bands ``(low, high, label)``; the Figure.

    Parameters
    ----------
    x, curves, labels
        Abscissa ``(n,)``, ordinates ``(len(labels), n)`` and the legend label of each curve.
    xlabel, ylabel, title
        Axis labels and title (no title when empty).
    highlight
        Index of the curve drawn thick and black (the nominal one).
    bands
        ``(low, high, label)`` x-ranges shaded behind the curves.
    xscale
        ``"linear"`` or ``"log"``.
    ax, size
        Axes to draw into, else a new figure of ``size`` inches.

    Returns
    -------
    matplotlib.figure.Figure
        The figure of ``ax`` or the new one.
    """
    x = np.asarray(x, dtype=float)
    curves = np.atleast_2d(np.asarray(curves, dtype=float))
    if curves.shape != (len(labels), x.size):
        raise CircuitlabError("curve_family_figure: curves must be (len(labels), len(x))")
    own = ax is None
    if own:
        figure, ax = new_figure(size=size)
    else:
        figure = ax.figure
    shades = ("#d6eaf8", "#fdebd0", "#e8f8f5", "#f5eef8")
    for k, (low, high, label) in enumerate(bands):
        ax.axvspan(low, high, color=shades[k % len(shades)], alpha=0.9, lw=0, label=label, zorder=0)
    colors = _colors(len(labels))
    for k, label in enumerate(labels):
        nominal = highlight is not None and k == highlight
        ax.plot(x, curves[k], color="black" if nominal else colors[k], lw=2.4 if nominal else 1.5, label=label)
    ax.set_xscale(xscale)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if own:
        legend_outside(figure, (ax,))
    else:  # the caller's axes: its figure may not reserve room outside them
        ax.legend(fontsize=8, framealpha=0.85)
    if title:
        ax.set_title(title)
    return figure


def rw_family_figure(
    exploration: Any,
    *,
    rw: Sequence[float] | None = None,
    highlight: Sequence[float] = (),
    ax: Any = None,
    title: str | None = None,
) -> Any:
    """``Vout(F)`` of the FSR bridge for several ``Rw`` (thesis Fig. 2.10).

    Parameters
    ----------
    exploration
        A :class:`~circuitlab.explore.RwExploration` (its model gives
        the curves, its bands are shaded).
    rw
        Resistances to draw (default: 1 kΩ, 2.2 kΩ, 30 kΩ and the best).
    highlight
        Resistances drawn thick (default the best candidate).
    ax
        Axes to draw into (default a new figure).
    title
        Title (default names the ranking's E-series).
    """
    from circuitlab.values import format_engineering

    chosen = sorted(set(rw)) if rw is not None else sorted(set(exploration.plot_values()))
    highlight = tuple(highlight) or (exploration.best.rw,)
    low, high = exploration.force_range
    force = np.linspace(low, high, 300)
    curves = exploration.vout(force[None, :], np.array(chosen)[:, None])
    labels = []
    for value in chosen:
        item = exploration.evaluate(value)
        fom = exploration.fom_text(item)
        labels.append(f"Rw = {format_engineering(value, 'Ω', digits=3)} (FOM {fom})")
    nominal = next((k for k, value in enumerate(chosen) if any(abs(value - h) < 1e-6 * h for h in highlight)), None)
    if exploration.figure_of_merit == "resolution":
        # the resolution figure of merit is the worst LSB / |dVout/dF| over the whole force range
        bands = [(low, high, f"resolution searched over {low:g}–{high:g} N")]
    else:
        bands = [(lo, hi, f"band {lo:g}–{hi:g} N") for lo, hi in exploration.bands]
    figure = curve_family_figure(
        force, curves, labels, xlabel="force F (N)", ylabel="Vout (V)",
        title=title if title is not None else f"FSR bridge output for several Rw ({exploration.series} ranking)",
        highlight=nominal, bands=bands, ax=ax)
    axes = figure.axes[0] if ax is None else ax
    if exploration.figure_of_merit == "resolution":
        best = exploration.best
        axes.plot([best.worst_resolution_force], exploration.vout(best.worst_resolution_force, best.rw),
                  marker="v", color="black", ls="none", label=f"worst resolution of the best, "
                                                                f"{best.worst_resolution_force:.3g} N")
    adc = getattr(exploration, "adc_range", None)
    if adc is not None:
        for level in adc:
            axes.axhline(level, color=_LIMIT_COLOR, ls="--", lw=1.0)
        axes.axhspan(adc[0], adc[1], color=_LIMIT_COLOR, alpha=0.04, lw=0, label=f"ADC input {adc[0]:g}..{adc[1]:g} V")
    if exploration.figure_of_merit == "resolution" or adc is not None:
        # more entries: beside the axes, where they cover no curve
        axes.legend(fontsize=8, framealpha=0.85, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return figure


def histogram_figure(
    samples: Any,
    *,
    label: str,
    unit: str = "",
    limits: tuple[float | None, float | None] | None = None,
    nominal: float | None = None,
    bins: int = 50,
    title: str | None = None,
    ax: Any = None,
    size: tuple[float, float] = (7.0, 4.2),
) -> Any:
    """Histogram of Monte Carlo samples with the accepted limits and the nominal value.

    Parameters
    ----------
    samples
        Metric values; non-finite ones are left out.
    label, unit
        Name and unit of the metric (axis label and title).
    limits
        ``(lower, upper)`` specification limits (either may be ``None``); drawn
        dashed, and the fraction inside them is given in the title.
    nominal
        Nominal value, drawn as a black line.
    bins
        Number of histogram bins.
    title
        Axes title; default the sample count and the fraction within the limits.
    ax
        Axes to draw into (default a new figure).
    size
        Size in inches of a new figure.

    Returns
    -------
    matplotlib.figure.Figure
        The figure of ``ax`` or the new one.
    """
    samples = np.asarray(samples, dtype=float).ravel()
    samples = samples[np.isfinite(samples)]
    if samples.size == 0:
        raise CircuitlabError("histogram_figure: no finite samples")
    if ax is None:
        figure, ax = new_figure(size=size)
    else:
        figure = ax.figure
    ax.hist(samples, bins=int(bins), color="#5dade2", edgecolor="white")
    if limits is not None:
        for bound in limits:
            if bound is not None:
                ax.axvline(bound, color=_LIMIT_COLOR, lw=1.5, ls="--")
        inside = np.ones(samples.size, dtype=bool)
        if limits[0] is not None:
            inside &= samples >= limits[0]
        if limits[1] is not None:
            inside &= samples <= limits[1]
        ax.set_title(f"{label}: {samples.size} samples, {100 * inside.mean():.1f} % within limits")
    else:
        ax.set_title(f"{label}: {samples.size} samples")
    if nominal is not None:
        ax.axvline(nominal, color="black", lw=1.2, label="nominal")
    if title is not None:
        ax.set_title(title)
    ax.set_xlabel(f"{label} ({unit})" if unit else label)
    ax.set_ylabel("count")
    ax.grid(True, alpha=0.3)
    return figure


def yield_histograms_figure(
    panels: Sequence[tuple[str, str, Any, float | None, float | None, float | None]],
    *,
    columns: int = 2,
    title: str = "",
) -> Any:
    """Small multiples: one Monte Carlo histogram per specification target with its limits and nominal.

    Parameters
    ----------
    panels
        ``(name, unit, samples, lower, upper, nominal)`` per target; the
        panel title gives the fraction of samples within the limits.
    columns
        Panels per row.
    title
        Figure title.
    """
    if not panels:
        raise CircuitlabError("yield_histograms_figure: no panels")
    columns = max(1, min(columns, len(panels)))
    rows = -(-len(panels) // columns)
    figure, axes = new_figure(rows=rows, columns=columns, size=(4.2 * columns, 2.7 * rows + 0.9))
    axes = np.atleast_1d(axes).ravel()
    for ax, (name, unit, samples, lower, upper, nominal) in zip(axes, panels):
        values = np.asarray(samples, dtype=float).ravel()
        finite = values[np.isfinite(values)]
        inside = np.isfinite(values)
        if lower is not None:
            inside &= values >= lower
        if upper is not None:
            inside &= values <= upper
        off_scale = []
        if finite.size:
            low, high = float(finite.min()), float(finite.max())
            span = max(high - low, 1e-12 * max(abs(low), abs(high), 1e-300))
            # the view shows the samples; a limit more than one sample span away is named, not drawn,
            # or the bars would shrink to hairlines
            view = [low - 0.08 * span, high + 0.08 * span]
            for bound in (lower, upper):
                if bound is None:
                    continue
                if low - span <= bound <= high + span:
                    view = [min(view[0], bound - 0.05 * span), max(view[1], bound + 0.05 * span)]
                else:
                    off_scale.append(bound)
            ax.hist(finite, bins=40, range=(low, high) if high > low else None, color="#5dade2", lw=0)
            ax.set_xlim(*view)
        for bound in (lower, upper):
            if bound is not None and bound not in off_scale:
                ax.axvline(bound, color=_LIMIT_COLOR, lw=1.4, ls="--", label="specification limits")
        if nominal is not None:
            ax.axvline(nominal, color="black", lw=1.2, label="nominal design")
        note = ("\n(limits " + ", ".join(f"{bound:.5g}" for bound in off_scale) + " off scale)") if off_scale else ""
        ax.set_title(f"{name}: {100 * inside.mean():.1f} % within limits{note}", fontsize=9)
        ax.set_xlabel(f"{name} ({unit})" if unit else name, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
    for ax in axes[len(panels):]:
        ax.set_visible(False)
    legend_outside(figure, axes[:len(panels)])
    if title:
        figure.suptitle(title, fontsize=10)
    return figure

def transient_figure(
    time: Any,
    signals: Mapping[str, Any],
    *,
    title: str = "",
    sample_rate: float | None = None,
    sampled: str | None = None,
    ax: Any = None,
    size: tuple[float, float] = (8.0, 4.8),
) -> Any:
    """Signals against time (ms axis); ``sampled`` is marked at ``sample_rate`` instants.

    Parameters
    ----------
    time
        Time in seconds, shape ``(n,)``.
    signals
        Name -> voltages of the same length as ``time``.
    title
        Figure title (none when empty).
    sample_rate
        Sampling rate (Hz) of the ADC marks.
    sampled
        Name of the signal the ADC samples: drawn thick, with dots at the
        sampling instants (linear interpolation).
    ax
        Axes to draw into (default a new figure).
    size
        Size in inches of a new figure.

    Returns
    -------
    matplotlib.figure.Figure
        The figure of ``ax`` or the new one.
    """
    time = np.asarray(time, dtype=float)
    own = ax is None
    if own:
        figure, ax = new_figure(size=size)
    else:
        figure = ax.figure
    colors = _colors(max(len(signals), 1))
    for k, (name, values) in enumerate(signals.items()):
        values = np.asarray(values, dtype=float)
        thick = name == sampled
        ax.plot(time * 1e3, values, lw=2.0 if thick else 0.8, color="black" if thick else colors[k],
                alpha=1.0 if thick else 0.75, label=name)
    if sample_rate is not None and sampled is not None and sampled in signals:
        instants = np.arange(time[0], time[-1], 1.0 / sample_rate)
        ax.plot(instants * 1e3, np.interp(instants, time, np.asarray(signals[sampled], dtype=float)), ".",
                color=_LIMIT_COLOR, ms=4, label=f"{sampled} sampled at {_hz(sample_rate)}")
    ax.set_xlabel("time (ms)")
    # a branch current i(V1) among the signals: the axis is no longer only volts
    ax.set_ylabel("value" if any(str(name).startswith("i(") for name in signals) else "voltage (V)")
    ax.grid(True, alpha=0.3)
    if own:
        legend_outside(figure, (ax,))
    else:  # the caller's axes: its figure may not reserve room outside them
        ax.legend(fontsize=8, framealpha=0.85)
    if title:
        ax.set_title(title)
    return figure


def noise_density_figure(
    frequency: Any,
    total: Any,
    contributions: Mapping[str, Any],
    *,
    unit: str = "V/√Hz",
    title: str = "",
    band: tuple[float, float] | None = None,
    ax: Any = None,
    size: tuple[float, float] = (7.5, 4.5),
) -> Any:
    """A noise density (thick) and named contributions (thin) against frequency, log-log.

    Parameters
    ----------
    frequency, total
        Frequencies in Hz and the total density, shape ``(n,)``.
    contributions
        Label -> density of one source, each shape ``(n,)`` (drawn in order).
    unit, title
        Unit of the densities (y label); axes title (none when empty).
    band
        ``(low, high)`` in Hz shaded behind the curves (the band of interest).
    ax, size
        Axes to draw into, else a new figure of ``size`` inches.
    """
    frequency = np.asarray(frequency, dtype=float)
    if ax is None:
        figure, ax = new_figure(size=size)
    else:
        figure = ax.figure
    if band is not None:
        ax.axvspan(band[0], band[1], color="#d6eaf8", alpha=0.9, lw=0, label="band", zorder=0)
    ax.loglog(frequency, np.asarray(total, dtype=float), color="black", lw=2.2, label="total")
    for color, (label, density) in zip(_colors(len(contributions)), contributions.items()):
        ax.loglog(frequency, np.asarray(density, dtype=float), color=color, lw=1.3, label=label)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel(f"noise density ({unit})")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, framealpha=0.85)
    if title:
        ax.set_title(title)
    return figure


def samples_scatter_figure(
    x: Any,
    samples: Any,
    *,
    failing: Any = None,
    limits: tuple[float | None, float | None] | None = None,
    xlabel: str = "",
    ylabel: str = "",
    max_points: int = 20000,
    ax: Any = None,
    size: tuple[float, float] = (6.0, 4.0),
) -> Any:
    """Monte Carlo samples of a metric against one part's value, the failing ones in red.

    Parameters
    ----------
    x, samples
        The part's sampled values and the metric of the same samples, shape ``(n,)``.
    failing
        Boolean mask of the failing samples (default none fail).
    limits
        ``(lower, upper)`` drawn as dashed horizontal lines (either may be ``None``);
        with limits the failing samples are counted in the legend.
    xlabel, ylabel
        Axis labels.
    max_points
        Most points drawn per class: every failing sample up to this many, the
        passing ones thinned evenly to it.
    ax
        Axes to draw into (default a new figure).
    size
        Size in inches of a new figure.

    Returns
    -------
    matplotlib.figure.Figure
        The figure of ``ax`` or the new one.
    """
    x = np.asarray(x, dtype=float)
    samples = np.asarray(samples, dtype=float)
    failing = np.zeros(samples.size, dtype=bool) if failing is None else np.asarray(failing, dtype=bool)
    if ax is None:
        figure, ax = new_figure(size=size)
    else:
        figure = ax.figure
    passing_index = np.flatnonzero(~failing)
    failing_index = np.flatnonzero(failing)
    passing_index = passing_index[::max(1, passing_index.size // max_points)]
    failing_index = failing_index[::max(1, failing_index.size // max_points)]
    shown = np.where(np.isfinite(samples), samples, np.nan)
    bounds = [value for value in (limits or ()) if value is not None]
    ax.plot(x[passing_index], shown[passing_index], ".", ms=2, alpha=0.5, color="C0",
            label="within the limits" if bounds else "samples")
    if bounds:
        count = int(failing.sum())
        ax.plot(x[failing_index], shown[failing_index], ".", ms=3, alpha=0.8, color="C3",
                label=f"failing ({count} of {samples.size}, {100 * count / samples.size:.3g} %)")
        for value in bounds:
            ax.axhline(value, color="C3", lw=1.5, ls="--")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, alpha=0.3)
    return figure


def range_bars_figure(
    labels: Sequence[str],
    low: Any,
    high: Any,
    *,
    xlabel: str = "",
    title: str | None = None,
    reference: float | None = None,
    limits: tuple[float | None, float | None] | None = None,
    ax: Any = None,
    size: tuple[float, float] = (6.5, 4.0),
) -> Any:
    """One horizontal bar per label from ``low`` to ``high``, the first label on top.

    Parameters
    ----------
    labels
        Row names (elements, analyses, channels).
    low, high
        Ends of each bar, same length as ``labels``; a non-finite end draws no bar.
    xlabel, title
        Axis label and title.
    reference, limits
        A value drawn as a black line (the nominal, zero); ``(lower, upper)`` drawn dashed (either may be None).
    ax, size
        Axes to draw into (default a new figure of ``size`` inches).

    Examples
    --------
    >>> figure = range_bars_figure(["R1", "C1"], [-0.2, -0.1], [0.3, 0.1], reference=0.0)
    >>> {label.get_text(): float(label.get_position()[1]) for label in figure.axes[0].get_yticklabels()}  # R1 on top
    {'R1': 1.0, 'C1': 0.0}
    >>> [round(float(bar.get_width()), 3) for bar in figure.axes[0].patches]  # high - low
    [0.5, 0.2]
    """
    low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    if not (len(labels) == low.size == high.size):
        raise CircuitlabError("range_bars_figure: labels, low and high differ in length")
    if ax is None:
        figure, ax = new_figure(size=size)
    else:
        figure = ax.figure
    rows = np.arange(len(labels))[::-1]
    drawn = np.isfinite(low) & np.isfinite(high)
    ax.barh(rows[drawn], (high - low)[drawn], left=low[drawn], color="#5dade2", edgecolor="#2e86c1")
    ax.set_yticks(rows, list(labels))
    if reference is not None:
        ax.axvline(reference, color="black", lw=1.2)
    for bound in limits or ():
        if bound is not None:
            ax.axvline(bound, color=_LIMIT_COLOR, lw=1.5, ls="--")
    ax.set_xlabel(xlabel)
    if title is not None:
        ax.set_title(title)
    ax.grid(True, axis="x", alpha=0.3)
    return figure


def decisions_figure(time: Any, rows: Any, labels: Sequence[str], *, final: Any = None, title: str = "",
                     ax: Any = None, size: tuple[float, float] = (7.5, 3.5)) -> Any:
    """0/1 decisions against time as stacked steps: ``rows`` above, ``final`` (black) at the bottom.

    Parameters
    ----------
    time, rows, labels
        Sample times (s) ``(n,)``, decisions ``(k, n)`` and their legend labels.
    final, title
        The final decision ``(n,)`` (None: none), drawn as "slip"; axes title.
    ax, size
        Axes to draw into (default a new figure of ``size`` inches).
    """
    if ax is None:
        figure, ax = new_figure(size=size)
    else:
        figure = ax.figure
    time = np.asarray(time, dtype=float)
    for index, (row, label) in enumerate(zip(np.atleast_2d(rows), labels)):
        ax.step(time, np.asarray(row, dtype=float) * 0.8 + 1.2 * (index + 1), where="post", label=label)
    if final is not None:
        ax.step(time, np.asarray(final, dtype=float) * 0.8, where="post", color="black", label="slip")
    ax.set_xlabel("time (s)")
    ax.set_yticks([])
    if title:
        ax.set_title(title)
    ax.legend(loc="upper right", fontsize="small")
    return figure
