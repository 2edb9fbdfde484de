"""Build the report of a design: analyses, figures (PNG + SVG) and one self-contained HTML page.

:func:`build_report` runs the built-in engine only (no ngspice, no network); what each section
shows is tabled in docs/reports.md, "Design reports".  It never writes into the design folder
nor over an input file: it refuses (:class:`ReportError`) before creating anything, and every
file is written atomically.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import field, replace
from pathlib import Path
from typing import Any

import numpy as np

from circuitlab.analysis.results_export import json_safe
from circuitlab.data_classes import dataclass
from circuitlab.errors import CircuitlabError
from circuitlab.netlist import registry
from circuitlab.report.format import UNITS as _UNITS
from circuitlab.report.format import fmt as _fmt
from circuitlab.report.format import limits_text as _limits_text
from circuitlab.report.format import tolerance_text as _tolerance_text

__all__ = ["ReportError", "ReportResult", "build_report", "check_output_folder", "corner_sensitivities",
           "default_frequency_range"]


class ReportError(CircuitlabError):
    """The report cannot be written where it was asked to be."""


@dataclass(frozen=True)
class ReportResult:
    """What :func:`build_report` wrote.

    Attributes
    ----------
    folder
        The output folder.
    html
        The self-contained HTML report.
    figures
        Figure name -> ``(png path, svg path)``.
    files
        Every file written (HTML, figures, CSV), in writing order.
    notes
        Analyses that were skipped or approximated, one sentence each.
    seconds
        Wall-clock time of the build.
    schematic
        The schematic drawn from the netlist (SVG, also inline in the HTML), or ``None``.
    """

    folder: Path
    html: Path
    figures: Mapping[str, tuple[Path, Path]]
    files: tuple[Path, ...]
    notes: tuple[str, ...] = ()
    seconds: float = 0.0
    schematic: Path | None = None

    @property
    def paths(self) -> tuple[Path, ...]:
        """Alias of :attr:`files`."""
        return self.files

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary: the paths as text, the figures' PNG and SVG paths, notes and build time."""
        return json_safe({"folder": str(self.folder), "html": str(self.html),
                          "figures": {name: {"png": str(png), "svg": str(svg)}
                                      for name, (png, svg) in self.figures.items()},
                          "files": [str(path) for path in self.files], "notes": list(self.notes),
                          "seconds": self.seconds, "schematic": None if self.schematic is None else str(self.schematic)})


# ---------------------------------------------------------------------------
# Output-folder safety
# ---------------------------------------------------------------------------


def _inside(path: Path, folder: Path) -> bool:
    try:
        path.relative_to(folder)
        return True
    except ValueError:
        return False


def _design_inputs(design: Any) -> list[Path]:
    inputs = {Path(design.source).resolve(), Path(design.netlist_path).resolve()}
    folder = Path(design.folder).resolve()
    if folder.is_dir():
        for path in folder.rglob("*"):
            if path.is_file():
                inputs.add(path.resolve())
    source = getattr(design.circuit, "source", None)
    if isinstance(source, str) and source and os.path.isfile(source):
        inputs.add(Path(source).resolve())
    # .include/.lib files and PWL data, wherever they are (designs share designs/lib/tl074.lib)
    inputs.update(Path(path).resolve() for path in getattr(design, "input_files", ()) or ())
    return sorted(inputs)


def check_output_folder(design: Any, output_dir: str | os.PathLike[str]) -> Path:
    """Resolve ``output_dir`` (not created); refuse the design folder, anything inside it, or an input.

    Parameters
    ----------
    design, output_dir
        The design (its folder and input files), and the requested report folder.

    Raises
    ------
    ReportError
        With a one-line message naming the folder.
    """
    folder = Path(design.folder).resolve()
    target = Path(output_dir).expanduser().resolve()
    if target == folder or _inside(target, folder):
        raise ReportError(
            f"refusing to write the report into the design folder {folder}; choose an output folder "
            "outside it (e.g. -o slip_report)", source=str(output_dir))
    for item in _design_inputs(design):
        if target == item:
            raise ReportError(f"refusing to use the input file {item} as the report folder",
                              source=str(output_dir))
    if target.exists() and not target.is_dir():
        raise ReportError("the report output path exists and is not a folder", source=str(output_dir))
    return target


# ---------------------------------------------------------------------------
# Helpers
# ---------------------------------------------------------------------------


@dataclass
class _Builder:
    design: Any
    folder: Path
    inputs: list[Path]
    progress: Callable[[str], None]
    formats: tuple[str, ...]
    files: list[Path] = field(default_factory=list)
    figures: dict[str, tuple[Path, Path]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    body: list[str] = field(default_factory=list)

    def write_figure(self, name: str, figure: Any, caption: str) -> str:
        from circuitlab.io.files import atomic_write_bytes
        from circuitlab.report import html
        from circuitlab.figures import figure_bytes

        png = figure_bytes(figure, "png")
        png_path = self._write(f"{name}.png", png, atomic_write_bytes)
        svg_path = png_path
        links = []
        if "svg" in self.formats:
            svg_path = self._write(f"{name}.svg", figure_bytes(figure, "svg"), atomic_write_bytes)
            links.append(("[SVG]", svg_path.name))
        links.insert(0, ("[PNG]", png_path.name))
        self.figures[name] = (png_path, svg_path)
        return html.figure(png, caption, links=links)

    def write_text(self, name: str, text: str) -> Path:
        from circuitlab.io.files import atomic_write_text

        return self._write(name, text, atomic_write_text)

    def _write(self, name: str, data: Any, writer: Callable[..., Path]) -> Path:
        path = self.folder / name
        resolved = path.resolve()
        if _inside(resolved, Path(self.design.folder).resolve()):  # belt and braces
            raise ReportError(f"refusing to write {resolved} inside the design folder")
        writer(path, data, inputs=self.inputs)
        self.files.append(path)
        return path


# ---------------------------------------------------------------------------
# Sections
# ---------------------------------------------------------------------------


def _summary_section(b: _Builder, spec_report: Any, check_report: Any) -> None:
    from circuitlab.report import html

    design = b.design
    items = [("design", design.name), ("description", design.description),
             ("netlist", Path(design.netlist_path).name), ("main analysis", design.io.analysis),
             ("output node", design.io.output)]
    if design.io.input:
        items.append(("input source", design.io.input))
    if design.io.envelope:
        items.append(("envelope node", design.io.envelope))
    spec = design.spec
    if spec.band_hz is not None:
        items.append(("band of interest", f"{_fmt(spec.band_hz[0], 'Hz')} – {_fmt(spec.band_hz[1], 'Hz')}"))
    if spec.sampling_rate_hz is not None:
        items.append(("sampling rate", f"{_fmt(spec.sampling_rate_hz, 'Hz')} (Nyquist {_fmt(spec.nyquist_hz, 'Hz')})"))
    if spec.rails_v is not None:
        items.append(("supply rails", f"{spec.rails_v[0]:g} V / {spec.rails_v[1]:g} V"))
    if spec_report is not None:
        missed = [r.name for r in spec_report.results if not r.passed]
        items.append(("specification", "all targets met" if not missed else "missed: " + ", ".join(missed)))
    if check_report is not None:
        counts: dict[str, int] = {}
        for finding in check_report.findings:
            counts[finding.severity] = counts.get(finding.severity, 0) + 1
        items.append(("checks", ", ".join(f"{n} {s}" for s, n in counts.items()) or "none"))
    b.body.append(html.heading(f"Design report: {design.name}", level=1))
    b.body.append(html.definition_list(items))


def _schematic_section(b: _Builder) -> Path | None:
    """The schematic drawn from the netlist (:mod:`circuitlab.report.schematic`), inline and as schematic.svg."""
    from circuitlab.report import html
    from circuitlab.report.schematic import schematic_of_circuit

    design = b.design
    io = design.io
    roles = {io.output: "output"}
    if io.envelope:
        roles[io.envelope] = "envelope"
    if io.sampled_node and io.sampled_node != io.output:
        roles[io.sampled_node] = "sampled" if io.sampled_node != io.envelope else "envelope, sampled"
    drawing = schematic_of_circuit(design.circuit, title=design.name, input_source=io.input, roles=roles)
    path = b.write_text("schematic.svg", drawing.svg)
    b.body.append(html.heading("Schematic", anchor="schematic"))
    b.body.append(html.paragraph("Drawn from the netlist with an automatic layout: each net is a vertical wire, "
                                 "ordered along the signal flow from the input; grounded parts hang below their "
                                 "net; crossing wires without a dot are not connected.", css_class="note"))
    b.body.append(f'<figure class="schematic">{drawing.svg}<figcaption>{html.escape(drawing.title)} '
                  f'<a href="{html.escape(path.name)}">[SVG]</a></figcaption></figure>')
    return path


def _netlist_section(b: _Builder) -> None:
    from circuitlab.report import html

    text = Path(b.design.netlist_path).read_text(encoding="utf-8", errors="replace")
    b.body.append(html.heading("Netlist", anchor="netlist"))
    b.body.append(html.paragraph(f"{Path(b.design.netlist_path).name} as stored in the design folder "
                                 "(it runs unchanged in ngspice and in circuitlab).", css_class="note"))
    b.body.append(html.preformatted(text))


def _component_rows(design: Any) -> list[list[str]]:
    from circuitlab.values import in_series

    values = design.element_values
    rows = []
    for element in design.circuit.elements:
        name = element.name
        letter = element.letter
        value = element.part_label()  # op-amps, diodes and subcircuits by part, the rest by value
        if value is None:
            raw_value = values.get(name)
            value = _fmt(raw_value, _UNITS.get(letter, "")) if np.ndim(raw_value) == 0 else "–"
            if registry.is_source(element):
                value = f"DC {value}"
        tolerance = design.tolerance_of(name)
        series = design.series_of(name) if registry.is_passive(element) else None
        membership = ""
        if series and registry.is_passive(element) and name.upper() not in design.off_board:
            raw_value = values.get(name)
            try:
                membership = "yes" if in_series(float(raw_value), series) else "NO"
            except (TypeError, ValueError):
                membership = "?"
        package = design.package_of(name) if letter in "RCLD" and name.upper() not in design.off_board else ""
        where = "off board" if name.upper() in design.off_board else "on board"
        rows.append([name, element.kind if hasattr(element, "kind") else letter, " ".join(element.nodes), value,
                     _tolerance_text(tolerance), "not checked (off board)" if series and not membership else
                     f"{series} ({membership})" if series else "–", package or "–",
                     where])
    for name, expression in design.circuit.params:
        tolerance = design.tolerance_of(name)
        value = design.param_values.get(name)
        rows.append([name, ".param", "–", _fmt(value) if value is not None else expression.text,
                     _tolerance_text(tolerance), "–", "–", "–"])
    return rows


def _component_section(b: _Builder) -> None:
    from circuitlab.report import html

    b.body.append(html.heading("Components", anchor="components"))
    b.body.append(html.table(["name", "kind", "nodes", "value", "tolerance", "series (member)", "package", "placement"],
                             _component_rows(b.design)))


def _spec_section(b: _Builder, spec_report: Any) -> None:
    from circuitlab.report import html

    b.body.append(html.heading("Specification: measured against target", anchor="spec"))
    if spec_report is None:
        b.body.append(html.paragraph("The specification could not be evaluated (see the notes).", css_class="note"))
        return
    rows = []
    for r in spec_report.results:
        unit = r.target.unit
        verdict = html.raw('<span class="ok">met</span>' if r.passed else '<span class="missed">MISSED</span>')
        rows.append([r.name, _limits_text(r.target),
                     _fmt(r.formula_value, unit), _fmt(r.measured_value, unit),
                     f"{r.margin:.2f}" if math.isfinite(r.margin) else "–", verdict, r.target.note])
    b.body.append(html.table(["target", "limits", "closed form", "measured", "margin", "verdict", "note"], rows,
                             numeric=(2, 3, 4)))
    b.body.append(html.paragraph("margin: fraction of the tolerance band left (1 on target, 0 at a limit, "
                                 "< 0 outside).", css_class="note"))


def _check_section(b: _Builder, check_report: Any) -> None:
    from circuitlab.report import html

    b.body.append(html.heading("Design-rule checks", anchor="checks"))
    if check_report is None:
        b.body.append(html.paragraph("The design-rule checks are not available in this build (see the notes).",
                                     css_class="note"))
        return
    rows = []
    for f in check_report.findings:
        measured = _fmt(f.measured, f.unit) if f.measured is not None else "–"
        limit = _fmt(f.limit, f.unit) if f.limit is not None else "–"
        text = f.explanation + (f" Suggestion: {f.suggestion}" if f.suggestion else "")
        rows.append([f.id, html.raw(html.severity_badge(f.severity)), ", ".join(f.elements) or "–", measured, limit,
                     f"{f.margin:.2f}" if f.margin is not None and math.isfinite(f.margin) else "–", text])
    b.body.append(html.table(["check", "severity", "elements", "measured", "limit", "margin", "explanation"], rows,
                             numeric=(3, 4, 5), css_class="checks"))
    for note in getattr(check_report, "notes", ()) or ():
        b.body.append(html.paragraph(str(note), css_class="note"))


# --------------------------------------------------------------- AC figures


def default_frequency_range(design: Any) -> tuple[float, float]:
    """Default ``(fstart, fstop)`` of the AC figures: two decades around the band, Hz targets and Nyquist.

    Parameters
    ----------
    design
        The design (its ``[spec]`` band, sampling rate and frequency targets).

    Returns
    -------
    tuple of float
        ``(fstart, fstop)`` in Hz, within 0.1 Hz – 100 MHz.
    """
    values: list[float] = []
    spec = design.spec
    if spec.band_hz is not None:
        values.extend(v for v in spec.band_hz if v > 0)
    if spec.sampling_rate_hz is not None:
        values.append(spec.sampling_rate_hz / 2)
    for target in spec.targets:
        if target.unit == "Hz":
            values.extend(v for v in (target.target, target.low, target.high) if v is not None and v > 0)
    if not values:
        return 1.0, 1e6
    low = 10 ** math.floor(math.log10(min(values)) - 2)
    high = 10 ** math.ceil(math.log10(max(values)) + 2)
    return max(low, 0.1), min(max(high, 1e6), 1e8)


def _spec_limits(design: Any, node: str, frequency: np.ndarray, response: np.ndarray) -> list[Any]:
    from circuitlab.figures import SpecLimit

    limits = []
    spec = design.spec
    if spec.band_hz is not None:
        low, high = spec.band_hz
        limits.append(SpecLimit(f"band of interest {_fmt(low, 'Hz')} – {_fmt(high, 'Hz')}", "band",
                                low=max(low, float(frequency[0])), high=high))
    if spec.sampling_rate_hz is not None:
        limits.append(SpecLimit(f"Nyquist {_fmt(spec.nyquist_hz, 'Hz')} (fs = {_fmt(spec.sampling_rate_hz, 'Hz')})",
                                "line", target=spec.nyquist_hz))
    with np.errstate(divide="ignore"):
        magnitude_db = 20 * np.log10(np.abs(response))
    for target in spec.targets:
        measure = target.measure
        limits_text = _limits_text(target)
        if target.unit == "Hz":  # pole and corner frequencies of the chain: drawn whatever node they are at
            where = f" (at {measure.node})" if measure is not None and measure.node.lower() != node.lower() else ""
            limits.append(SpecLimit(f"{target.name}{where}: {limits_text}", "frequency", low=target.low,
                                    high=target.high, target=target.target))
            continue
        if measure is not None and measure.node.lower() != node.lower():
            continue
        ideal = " (ideal op-amps)" if measure is not None and measure.ideal_opamps else ""
        if measure is not None and measure.kind in ("gain", "gain_db"):
            convert = (lambda v: None if v is None or v <= 0 else 20 * math.log10(v)) if measure.kind == "gain" \
                else (lambda v: v)
            limits.append(SpecLimit(f"{target.name}{ideal}: {limits_text} at {_fmt(measure.options['at_hz'], 'Hz')}",
                                    "gain_db", low=convert(target.low), high=convert(target.high),
                                    target=convert(target.target), at_hz=float(measure.options["at_hz"])))
        elif measure is not None and measure.kind == "attenuation_db" and target.low is not None:
            peak = float(np.nanmax(magnitude_db))
            limits.append(SpecLimit(f"{target.name}{ideal}: ≥ {target.low:g} dB below the pass band at "
                                    f"{_fmt(measure.options['at_hz'], 'Hz')}", "gain_db", high=peak - target.low,
                                    at_hz=float(measure.options["at_hz"])))
    for option_id in ("anti-alias",):
        if (spec.sampling_rate_hz is not None and design.checks.enabled(option_id) and design.io.analysis == "ac"
                and design.io.sampled_node.lower() == node.lower()):
            minimum = design.check_options(option_id).get("min_attenuation_db")
            if minimum is not None:
                reference = float(np.nanmax(magnitude_db))
                limits.append(SpecLimit(f"anti-alias check: ≥ {minimum:g} dB attenuation at Nyquist", "gain_db",
                                        high=reference - float(minimum), at_hz=float(spec.nyquist_hz)))
    return limits


def _measured_corners(design: Any, node: str, points: Sequence[float], *, ideal_reference: bool) -> list[float]:
    """The −3 dB points found on the plotted grid, measured as a ``corner`` spec target measures them.

    The first point is the ``edge = "low"`` corner when the response rises through it, the last the
    ``"high"`` one when it falls (:func:`circuitlab.design.spec.measure`, refined by bisection), so the
    Bode text, its legend, the family table and the specification table quote one number.  A point
    the measurement does not find within 5 % (outside its 1 Hz–10 MHz search) keeps its grid value.
    """
    from circuitlab.design.model import Measure
    from circuitlab.design.spec import measure
    from circuitlab.errors import CircuitlabError

    points = [float(p) for p in points]
    reference = "ideal_peak" if ideal_reference else "peak"
    for index, edge in ((0, "low"), (len(points) - 1, "high")):
        if not points:
            break
        try:
            value = float(measure(design, Measure("corner", node, {"edge": edge, "reference": reference})))
        except CircuitlabError:
            continue
        # only a measurement within 5 % of the grid's point is the same corner, and refines it
        if abs(math.log(value / points[index])) < math.log(1.05):
            points[index] = value
    return points


def _bode_section(b: _Builder, frequency: np.ndarray, response: np.ndarray) -> None:
    from circuitlab.report import html
    from circuitlab.figures import bode_figure

    design = b.design
    node = design.io.output
    limits = _spec_limits(design, node, frequency, response)
    title = f"{design.name}: V({node}) / {design.io.input}"
    reference = None
    peak = float(np.max(20 * np.log10(np.abs(response))))
    passband_db = None
    from circuitlab.analysis.ac import ac_analysis

    # the -3 dB points of circuitlab.halfpower on the exact response: below the DC gain when the
    # circuit passes DC, else below the pass band (with ideal op-amps, as the spec's f3db targets)
    exact = ac_analysis(design.linear_circuit(), node=node, source=design.io.input, frequencies=frequency)
    if design.circuit.flatten(check=False).opamps():
        ideal = ac_analysis(design.linear_circuit(), node=node, source=design.io.input, frequencies=frequency,
                            ideal_opamps=True)
        reference = (ideal.response, "ideal op-amps")
        passband_db = ideal.passband_db()
    corners = exact.half_power_points(passband_db=passband_db,
                                      band=design.spec.band_hz if passband_db is None else None)
    if passband_db is not None and corners.reference == "passband":
        corners = replace(corners, reference="ideal_passband")
    level_text = corners.describe()
    points = list(corners.frequencies)
    figure = bode_figure(frequency, response, title=title, label=f"V({node}) (op-amp models)" if reference
                         else f"V({node})", limits=limits, reference=reference, reference_db=corners.reference_db,
                         corners=points)
    b.body.append(html.heading("Frequency response", anchor="bode"))
    text = ", ".join(_fmt(p, "Hz") for p in points) or "none in the plotted range"
    b.body.append(html.paragraph(f"Peak gain {_fmt(peak, 'dB')}; −3 dB points ({level_text}): {text}. "
                                 "Shaded: accepted range of each frequency target (dashed line: the target) and "
                                 "the band of interest; markers: gain limits at their frequency. Phase: "
                                 "unwrapped from its principal value at the lowest plotted frequency (as in "
                                 "circuitlab sweep and bode.csv)."))
    b.body.append(b.write_figure("bode", figure, f"Bode magnitude and phase of V({node}) with the −3 dB points "
                                                 "and the specification limits"))
    csv_lines = ["freq_hz,mag_db,phase_deg"]
    phase = np.degrees(np.unwrap(np.angle(response)))
    for f, m, p in zip(frequency, 20 * np.log10(np.abs(response)), phase):
        csv_lines.append(f"{f:.10g},{m:.10g},{p:.10g}")
    b.write_text("bode.csv", "\n".join(csv_lines) + "\n")


def _e6_neighbours(value: float, count: int = 2) -> list[float]:
    from circuitlab.values import series_values

    candidates = series_values("E6", value / 20, value * 20)
    # relative guards: a nominal that is itself an E6 value is not listed as its own neighbour
    below = [v for v in candidates if v < value * (1 - 1e-9)][-count:]
    above = [v for v in candidates if v > value * (1 + 1e-9)][:count]
    return below + [value] + above


def corner_sensitivities(design: Any, frequency: np.ndarray) -> dict[str, float]:
    """How much each top-level R, C or L moves the −3 dB corners: ``Σ |d ln f / d ln x|`` over the corners.

    The corners are those of V(output) with ideal op-amps (the filter's designed corners, not the
    op-amp's closed-loop bandwidth), each 3.01 dB below that response's own peak; every element is
    raised by 1 % in one batched AC analysis (sample ``j`` perturbs element ``j`` only).

    Parameters
    ----------
    design
        The design.
    frequency
        Frequency grid (Hz) the corners are searched on.

    Returns
    -------
    dict
        Element name -> summed log-sensitivity (0 when no corner is in the grid or the element moves none).
    """
    from circuitlab.analysis.ac import ac_analysis
    from circuitlab.figures import minus_3db_points

    values = design.element_values
    names = [e.name for e in design.circuit.elements if registry.is_passive(e) and np.ndim(values.get(e.name)) == 0
             and float(values.get(e.name) or 0) > 0]
    if not names:
        return {}
    step = 1.01
    batch = {name: np.array([float(values[name]) * (step if k == j else 1.0) for k in range(len(names) + 1)])
             for j, name in enumerate(names)}
    response = ac_analysis(design.linear_circuit(), node=design.io.output, source=design.io.input,
                           frequencies=frequency, values=batch, ideal_opamps=True).response
    nominal = minus_3db_points(frequency, response[-1])
    result = {}
    for j, name in enumerate(names):
        moved = minus_3db_points(frequency, response[j])
        if len(moved) != len(nominal) or not len(nominal):
            result[name] = 0.0
            continue
        result[name] = float(sum(abs(math.log(m / n)) for m, n in zip(moved, nominal)) / math.log(step))
    return result


def _choose_family(b: _Builder, frequency: np.ndarray) -> tuple[str, list[float], str] | None:
    """The element that moves the corners most (on-board parts first), with E6 values around it."""
    design = b.design
    sensitivities = corner_sensitivities(design, frequency)
    on_board = {name: value for name, value in sensitivities.items() if name.upper() not in design.off_board}
    pool = on_board or sensitivities
    if pool:
        name = max(pool, key=lambda key: pool[key])
        if pool[name] > 0.05:
            nominal = float(design.element_values[name])
            where = "of the on-board parts" if on_board else "of the parts"
            return (name, _e6_neighbours(nominal),
                    f"{name} moves the −3 dB corners (ideal op-amps) most {where}: Σ |d ln f / d ln {name}| = "
                    f"{pool[name]:.2f}; E6 values around the nominal {_fmt(nominal, _UNITS.get(name[:1].upper(), ''))}")
    # no corner in the range: the element with the widest tolerance, nominal and both tolerance ends
    widest = None
    for element in design.circuit.elements:
        if not registry.is_a(element, registry.RESISTOR, registry.CAPACITOR):
            continue
        tolerance = design.tolerance_of(element.name)
        if tolerance is not None and (widest is None or tolerance.relative > widest[1]):
            widest = (element.name, tolerance.relative)
    if widest is not None:
        nominal = float(design.element_values[widest[0]])
        spread = widest[1]
        return (widest[0], [nominal * (1 - spread), nominal, nominal * (1 + spread)],
                f"{widest[0]} has the widest tolerance (±{100 * spread:g} %): nominal and both tolerance ends")
    return None


def _family_section(b: _Builder, frequency: np.ndarray, family: tuple[str, list[float], str],
                    open_loop: tuple[float, float] | None) -> None:
    from circuitlab.analysis.ac import ac_analysis
    from circuitlab.report import html
    from circuitlab.figures import family_figure, minus_3db_points

    design = b.design
    name, member_values, reason = family
    letter = name[:1].upper()
    result = ac_analysis(design.linear_circuit(), node=design.io.output, source=design.io.input,
                         frequencies=frequency, values={name: np.array(member_values, dtype=float)})
    nominal = float(design.element_values.get(name, member_values[len(member_values) // 2]))
    highlight = int(np.argmin([abs(math.log(v / nominal)) for v in member_values]))
    labels = [f"{name} = {_fmt(v, _UNITS.get(letter, ''))}" for v in member_values]
    figure = family_figure(frequency, result.response, labels, parameter=name, highlight=highlight,
                           open_loop=open_loop,
                           title=f"{design.name}: V({design.io.output}) for several {name}")
    # −3 dB points as the spec's f3db targets define them (reference = "ideal_peak"): 3.01 dB below
    # each member's pass-band gain with ideal op-amps, the level the Bode section uses too
    references = None
    corner_header = "−3 dB points (3.01 dB below the member's own peak)"
    if design.circuit.flatten(check=False).opamps():
        ideal = ac_analysis(design.linear_circuit(), node=design.io.output, source=design.io.input,
                            frequencies=frequency, values={name: np.array(member_values, dtype=float)},
                            ideal_opamps=True)
        references = [float(np.max(20 * np.log10(np.abs(row)))) for row in ideal.response]
        corner_header = "−3 dB points (3.01 dB below the member's pass-band gain with ideal op-amps)"
    rows = []
    for k, value in enumerate(member_values):
        magnitude = np.abs(result.response[k])
        corner = _measured_corners(design.with_values({name: value}), design.io.output,
                                   minus_3db_points(frequency, result.response[k],
                                                    reference_db=None if references is None else references[k]),
                                   ideal_reference=references is not None)
        rows.append([labels[k], _fmt(20 * math.log10(float(magnitude.max())), "dB"),
                     ", ".join(_fmt(c, "Hz") for c in corner) or "–"])
    b.body.append(html.heading(f"Family of responses over {name}", anchor="family"))
    b.body.append(html.paragraph(reason + "."))
    b.body.append(b.write_figure("family", figure, f"V({design.io.output}) for several {name}"
                                 + (" with the op-amp open-loop gain line" if open_loop else "")))
    b.body.append(html.table([name, "peak gain", corner_header], rows, numeric=(1,)))


def _gbw_section(b: _Builder, overall: tuple[np.ndarray, np.ndarray] | None) -> dict[str, float]:
    from circuitlab.checks.context import CheckContext
    from circuitlab.report import html
    from circuitlab.figures import StageGain, gbw_figure

    design = b.design
    context = CheckContext(design)
    opamps = [o for o in context.opamps if o.level != "ideal" and "a0" in o.values and "gbw" in o.values]
    if not opamps:
        b.notes.append("No op-amp with a finite gain-bandwidth product: the GBW figure is omitted.")
        return {}
    frequency = np.geomspace(1.0, 1e8, 561)
    stages = []
    gains: dict[str, float] = {}
    for opamp in opamps:
        noise = context.noise_gain(opamp.path, frequency)
        stages.append(StageGain(opamp.path, frequency, noise, opamp.values["a0"], opamp.values["gbw"]))
        band = design.spec.band_hz
        if band is not None and band[1] > 0:
            gains[opamp.path] = float(np.max(np.abs(context.noise_gain(opamp.path))))  # over the band, as gbw
        else:
            gains[opamp.path] = float(np.max(np.abs(noise)))
    figure = gbw_figure(stages, overall=overall, band_hz=design.spec.band_hz if design.io.analysis == "ac" else None,
                        title=f"{design.name}: op-amp open-loop gain against each stage's closed-loop gain")
    # the table uses the gbw check's definitions (its findings, so the two cannot disagree):
    # noise gain = the largest |1/β| over the band, closed-loop bandwidth = GBW / that, gain error
    # = -20·log10|1 + NG/A| at the band edge; the curve crossing the figure marks is a separate column
    from circuitlab.checks import gbw as gbw_check

    findings = {}
    if design.spec.band_hz is not None:
        findings = {f.elements[0]: f for f in gbw_check.check(context)
                    if f.details and "noise_gain" in f.details and f.elements}
    rows = []
    for stage in stages:
        finding = findings.get(stage.name)
        if finding is not None:
            noise_gain = finding.details["noise_gain"]
            bandwidth = finding.details["closed_loop_bandwidth_hz"]
            error = f"{finding.details['gain_error_db_at_band_edge']:.3f} dB"
        else:
            noise_gain = gains[stage.name]
            bandwidth = stage.gbw / noise_gain
            error = "–"
        rows.append([stage.name, f"{stage.a0:.3g}", _fmt(stage.gbw, "Hz"), f"{noise_gain:.4g}",
                     _fmt(bandwidth, "Hz"), _fmt(stage.closed_loop_bandwidth, "Hz"), error])
    b.body.append(html.heading("Gain-bandwidth: open loop against each stage", anchor="gbw"))
    b.body.append(html.paragraph(
        "For every op-amp the single-pole open-loop gain A0/(1 + jf/fp), fp = GBW/A0, is drawn against the "
        "noise gain 1/β of its stage (V(out) per volt in series with its + input, ideal network). The thesis' "
        "rule (keep the transfer function below the GBW line at every working frequency) is the visual "
        "version of the gbw check. The table uses the check's definitions: the noise gain is the largest "
        "|1/β| over the band of interest, the closed-loop bandwidth GBW / that noise gain, the gain error "
        "−20·log10|1 + NG/A| at the band edge. The figure marks where the two curves actually meet (column "
        "'|A| meets |1/β|'): the same for a flat noise gain (a non-inverting stage), higher where the noise "
        "gain falls above the band (a unity-gain Sallen-Key stage, whose 1/β drops to 1 at high frequency)."))
    b.body.append(b.write_figure("gbw", figure, "Open-loop gain line and noise gain of each op-amp stage"))
    b.body.append(html.table(["op-amp", "A0", "GBW", "noise gain (max over the band)",
                              "closed-loop bandwidth GBW / noise gain", "|A| meets |1/β| (figure)",
                              "gain error at band edge"], rows, numeric=(1, 2, 3, 4, 5, 6)))
    return gains


# --------------------------------------------------------------- DC designs


def _noise_section(b: _Builder) -> None:
    """Output noise density, the largest contributors and the integrated noise over the band."""
    from circuitlab.design.noise import noise_section
    from circuitlab.report import html

    try:
        noise = noise_section(b.design)
    except CircuitlabError as error:
        b.notes.append(f"Noise not computed: {error}")
        return
    low, high = noise.band_hz
    b.body.append(html.heading("Noise", anchor="noise"))
    referred = ("" if noise.input_rms is None else
                f", {_fmt(noise.input_rms, noise.result.input_unit)} rms referred to the input")
    b.body.append(html.paragraph(
        f"Integrated output noise of V({noise.result.node}) over the band {_fmt(low, 'Hz')} – {_fmt(high, 'Hz')}: "
        f"{_fmt(noise.output_rms_v, 'V')} rms{referred}, at the DC operating point (resistor thermal 4kTR, "
        "diode shot and flicker, op-amp en/in from the part library; circuitlab noise, docs/noise.md)."))
    b.body.append(b.write_figure("noise", noise.plot(), f"Output noise density of V({noise.result.node}) and its "
                                                         "largest contributors, the band shaded"))
    if noise.adc_lsb_v is not None:  # [adc]: the noise at its input in LSB, and what dominates
        b.body.append(html.paragraph(noise.adc_line()[0].upper() + noise.adc_line()[1:] + "."))
    rows = [[label, _fmt(rms, "V"), f"{100 * share:.1f} %"] for label, rms, share in noise.top]
    b.body.append(html.table(["contributor", "rms over the band", "share of the output noise power"], rows,
                             numeric=(1, 2)))
    for note in noise.notes:
        b.body.append(html.paragraph(str(note), css_class="note"))
    b.write_text("noise.csv", noise.to_csv())


def _dc_section(b: _Builder) -> None:
    from circuitlab.analysis.op import operating_point
    from circuitlab.report import html
    from circuitlab.figures import curve_family_figure

    design = b.design
    io = design.io
    if io.dc_param is None:
        return
    low, high = io.dc_range or design.spec.force_range_n or (0.0, 1.0)
    sweep = np.linspace(low, high, 200)
    point = operating_point(design.linear_circuit(), values={io.dc_param: sweep})
    vout = np.asarray(point.voltage(io.output), dtype=float)
    fsr = design.parts.fsr
    unit = "N" if fsr is not None and fsr.force_param.lower() == io.dc_param.lower() else ""
    xlabel = f"{io.dc_param} ({unit})" if unit else f".param {io.dc_param}"
    figure = curve_family_figure(sweep, vout[None, :], [f"V({io.output})"], xlabel=xlabel,
                                 ylabel=f"V({io.output}) (V)", title=f"{design.name}: DC transfer over .param {io.dc_param}")
    b.body.append(html.heading(f"DC transfer over {io.dc_param}", anchor="dc"))
    b.body.append(b.write_figure("dc_transfer", figure, f"V({io.output}) against .param {io.dc_param} "
                                                        "(DC operating points, built-in engine)"))
    lines = [f"{io.dc_param},v({io.output})"] + [f"{x:.10g},{y:.10g}" for x, y in zip(sweep, vout)]
    b.write_text("dc_transfer.csv", "\n".join(lines) + "\n")


def _rw_section(b: _Builder) -> None:
    from circuitlab.explore import explore_rw
    from circuitlab.report import html
    from circuitlab.figures import rw_family_figure

    design = b.design
    fsr = design.parts.fsr
    rw_param = next((name for name, _ in design.circuit.params if name.upper() == "RW"), None)
    if fsr is None or rw_param is None:
        return
    low, high = design.io.dc_range or (0.2, 10.0)
    exploration = explore_rw(series="E24", circuit=design.linear_circuit(), node=design.io.output,
                             force_param=fsr.force_param, rw_param=rw_param, force_range=(max(low, 0.2), high))
    figure = rw_family_figure(exploration, title=f"{design.name}: Vout(F) for several Rw (thesis Fig. 2.10)")
    rows = []
    for c in exploration.top(8):
        rows.append([c.rank, _fmt(c.rw, "Ω"), exploration.fom_text(c),
                     *(f"{x:.3f} V" for x in c.band_spans), f"{c.low_force_sensitivity:.3f} V/N",
                     *(f"{x:.3f} V" for x in c.subrange_spans)])
    for reference in (1e3, 2.2e3, 30e3):
        c = exploration.candidate(reference)
        if c.rank > 8:
            rows.append([c.rank, _fmt(c.rw, "Ω"), exploration.fom_text(c),
                         *(f"{x:.3f} V" for x in c.band_spans), f"{c.low_force_sensitivity:.3f} V/N",
                         *(f"{x:.3f} V" for x in c.subrange_spans)])
    headers = ["rank", "Rw", "FOM", *(f"ΔV {lo:g}–{hi:g} N" for lo, hi in exploration.bands),
               f"|dV/dF| at {exploration.force_range[0]:g} N",
               *(f"ΔV {lo:g}–{hi:g} N" for lo, hi in exploration.subranges)]
    b.body.append(html.heading("Choice of the bridge resistance Rw", anchor="rw"))
    b.body.append(html.paragraph(f"Figure of merit: {exploration.definition}. Model: {exploration.model}. "
                                 "The thesis' values 1 kΩ, 2.2 kΩ and 30 kΩ are listed with their ranks."))
    b.body.append(b.write_figure("rw_family", figure, "Vout(F) for several Rw with the force bands of the "
                                                      "figure of merit"))
    b.body.append(html.table(headers, rows, numeric=tuple(range(2, len(headers)))))
    b.write_text("rw_ranking.csv", exploration.to_csv())


# --------------------------------------------------------------- transient


def _burst_frequency(design: Any) -> float:
    source = design.circuit.element(design.io.input)
    waveform = getattr(source, "waveform", None)
    if waveform is not None and waveform.function.upper() == "SIN" and len(waveform.arguments) >= 3:
        try:
            return float(waveform.arguments[2].evaluate(design.param_values))
        except Exception:  # noqa: BLE001 - fall back to the band
            pass
    low, high = design.spec.band_hz or (100.0, 1000.0)
    return math.sqrt(max(low, 1.0) * high)


def _transient_section(b: _Builder, frequency: np.ndarray, response: np.ndarray) -> None:
    from circuitlab.report import html
    from circuitlab.figures import transient_figure

    try:
        from circuitlab.analysis.tran import transient
    except ImportError:
        b.notes.append("The transient engine is not available: the envelope response to a burst is omitted.")
        return
    design = b.design
    io = design.io
    burst_hz = _burst_frequency(design)
    gain = float(np.abs(np.interp(np.log10(burst_hz), np.log10(frequency), np.abs(response))))
    amplitudes = []
    if design.spec.input_amplitude_v:
        amplitudes.append(float(design.spec.input_amplitude_v))
    if gain > 0:
        drive = 2.0 / gain
        if not amplitudes or abs(drive / amplitudes[0] - 1) > 0.2:
            amplitudes.append(drive)
    stop, on, off = 0.06, 0.01, 0.03
    step = min(1.0 / (40 * burst_hz), 20e-6)
    times = np.arange(0.0, stop + step / 2, step / 4)
    gate = ((times >= on) & (times < off)).astype(float)
    sample_rate = design.spec.sampling_rate_hz
    b.body.append(html.heading("Envelope response to a burst", anchor="burst"))
    b.body.append(html.paragraph(
        f"Input: a {_fmt(burst_hz, 'Hz')} sine burst from {on * 1e3:g} ms to {off * 1e3:g} ms (the slip vibration), "
        f"through the full nonlinear circuit (diode included) with the built-in transient engine. "
        f"Amplitudes: " + ", ".join(_fmt(a, "V") for a in amplitudes) + " (the specification's input amplitude, "
        "and one that drives the output to about 2 V peak)."))
    rows = []
    for index, amplitude in enumerate(amplitudes):
        waveform = (times, amplitude * np.sin(2 * np.pi * burst_hz * times) * gate)
        started = time.perf_counter()
        result = transient(design.circuit, stop=stop, step=step, nodes=[io.output, io.envelope],
                           waveforms={io.input: waveform})
        elapsed = time.perf_counter() - started
        signals = {f"v({io.output})": result.voltage(io.output), f"v({io.envelope})": result.voltage(io.envelope)}
        figure = transient_figure(result.time, signals, sampled=f"v({io.envelope})", sample_rate=sample_rate,
                                  title=f"{design.name}: envelope for a {_fmt(amplitude, 'V')} burst at "
                                        f"{_fmt(burst_hz, 'Hz')}")
        name = f"burst_{index + 1}"
        b.body.append(b.write_figure(name, figure, f"V({io.output}) and the envelope V({io.envelope}) for a "
                                                   f"{_fmt(amplitude, 'V')} input burst"))
        envelope = result.voltage(io.envelope)
        out = result.voltage(io.output)
        peak_env = float(np.max(envelope))
        t_rise = float("nan")
        if peak_env > 0:
            above = np.nonzero(envelope >= 0.9 * peak_env)[0]
            if above.size:
                t_rise = float(result.time[above[0]] - on)
        rows.append([_fmt(amplitude, "V"), _fmt(float(np.max(out)), "V"), _fmt(peak_env, "V"),
                     f"{t_rise * 1e3:.2f} ms" if math.isfinite(t_rise) else "–",
                     _fmt(float(np.interp(off + 0.01, result.time, envelope)), "V"), f"{elapsed:.2f} s"])
        b.write_text(f"{name}.csv", result.to_csv(nodes=[io.output, io.envelope]))
    b.body.append(html.table(["input amplitude", f"peak V({io.output})", f"peak V({io.envelope})",
                              "time to 90 % of the peak", "envelope 10 ms after the burst", "simulation time"], rows,
                             numeric=(0, 1, 2, 3, 4, 5)))


# ---------------------------------------------------------------------------
# Entry point
# ---------------------------------------------------------------------------


def build_report(
    design: Any,
    output_dir: str | os.PathLike[str],
    *,
    family: tuple[str, Sequence[float]] | None = None,
    transient: bool = True,
    monte_carlo_samples: int = 2000,
    monte_carlo_seed: int = 1,
    frequency_range: tuple[float, float] | None = None,
    formats: Sequence[str] = ("png", "svg"),
    progress: Callable[[str], None] | None = None,
) -> ReportResult:
    """Write the report of ``design`` into ``output_dir``.

    Parameters
    ----------
    design
        A :class:`~circuitlab.design.Design` or the path of a design folder
        (or its ``design.toml``).
    output_dir
        Output folder (created if needed).  Must not be, nor lie in, the
        design folder, and must not be one of its input files.
    family
        ``(element, values)`` of the family figure; default chosen from the
        circuit (see the module docstring).
    transient
        Run the burst transient for designs with an envelope node.
    monte_carlo_samples
        Samples of the tolerance Monte Carlo yield of every ``[spec]``
        target (AC designs); 0 skips it.
    monte_carlo_seed
        Seed of the Monte Carlo (recorded in the report).
    frequency_range
        ``(fstart, fstop)`` in Hz of the Bode, family and GBW figures
        (default: two decades around the design's band, corners and Nyquist).
    formats
        Figure files written besides the embedded PNG: ``"png"`` and/or ``"svg"``.
    progress
        Called with a short message before each step (the CLI prints them on stderr).

    Raises
    ------
    ReportError
        When ``output_dir`` is inside the design folder or is an input file.
    """
    started = time.perf_counter()
    import matplotlib

    if "matplotlib.pyplot" not in sys.modules:
        matplotlib.use("Agg")  # headless; the figures use the OO API and an Agg canvas anyway
    from circuitlab.design import load_design
    from circuitlab.report import html

    if frequency_range is not None:
        low, high = (float(v) for v in frequency_range)
        if not (math.isfinite(low) and math.isfinite(high) and 0 < low < high):
            raise ReportError(f"the frequency range needs 0 < fstart < fstop, finite (got {low:g} Hz to {high:g} Hz)")
        frequency_range = (low, high)
    if int(monte_carlo_samples) < 0:
        raise ReportError(f"the Monte Carlo sample count must be >= 0 (got {monte_carlo_samples})")
    unknown = [f for f in formats if f not in ("png", "svg")]
    if unknown:
        raise ReportError(f"unknown figure format {unknown[0]!r} (png, svg)")
    say = progress or (lambda _message: None)
    if isinstance(design, (str, os.PathLike)):
        say(f"loading {os.fspath(design)}")
        design = load_design(design)
    folder = check_output_folder(design, output_dir)
    inputs = _design_inputs(design)
    if family is not None:
        design.circuit.with_values({family[0]: family[1][0]})  # an unknown name raises before any file is written
    folder.mkdir(parents=True, exist_ok=True)
    from circuitlab.report.channels import CHANNEL_SAMPLES, channels_section, reference_design

    # a hierarchical board: checks on the whole board, one channel in detail, every channel in one table
    board, design = design, reference_design(design)
    b = _Builder(design=design, folder=folder, inputs=inputs, progress=say, formats=tuple(formats))

    say("specification")
    try:
        spec_report = design.evaluate_spec()
    except CircuitlabError as error:
        spec_report = None
        b.notes.append(f"Specification not evaluated: {error}")
    say("design-rule checks")
    try:
        from circuitlab.checks import run_checks
    except ImportError:
        check_report = None
        b.notes.append("The design-rule checks (circuitlab.checks.run_checks) are not available in this build.")
    else:
        check_report = run_checks(board)

    _summary_section(b, spec_report, check_report)
    say("schematic")
    schematic = _schematic_section(replace(b, design=board) if board is not design else b)  # the whole board
    _netlist_section(b)
    _component_section(b)
    _spec_section(b, spec_report)
    _check_section(b, check_report)
    if board is not design:
        say("channels")
        from circuitlab.analysis.ac import frequency_grid

        channel_range = frequency_range or default_frequency_range(design)
        channels_section(b, board, check_report, samples=min(int(monte_carlo_samples), CHANNEL_SAMPLES),
                         seed=int(monte_carlo_seed), frequency=frequency_grid(*channel_range, 50))

    frequency = response = None
    if design.io.analysis == "ac" and design.io.input is not None:
        from circuitlab.analysis.ac import ac_analysis, frequency_grid

        say("AC analysis")
        fstart, fstop = frequency_range or default_frequency_range(design)
        frequency = frequency_grid(fstart, fstop, 100)
        if any(registry.is_diode(f.element) for f in design.circuit.flatten(check=False).elements):
            b.notes.append("Frequency responses are those of the circuit up to the rectifier (diodes opened), as "
                           "in the checks; the transient section uses the full nonlinear circuit.")
        response = ac_analysis(design.linear_circuit(), node=design.io.output, source=design.io.input,
                               frequencies=frequency).response
        say("Bode figure")
        _bode_section(b, frequency, response)
    elif design.io.analysis == "dc":
        say("DC transfer")
        _dc_section(b)
        say("Rw exploration")
        _rw_section(b)

    say("gain-bandwidth figure")
    overall = (frequency, response) if frequency is not None else None
    _gbw_section(b, overall)

    if frequency is not None and response is not None:
        chosen = None
        if family is not None:
            name, values = family
            chosen = (name, [float(v) for v in values], f"{name} as requested")
        else:
            chosen = _choose_family(b, frequency)
        if chosen is not None:
            say(f"family over {chosen[0]}")
            open_loop = None
            from circuitlab.checks.context import CheckContext

            opamps = [o for o in CheckContext(design).opamps if "a0" in o.values and "gbw" in o.values]
            if opamps:
                open_loop = (opamps[0].values["a0"], opamps[0].values["gbw"])
            _family_section(b, frequency, chosen, open_loop)
        if design.spec.band_hz is not None and design.io.input is not None:
            say("noise")
            _noise_section(b)
        if monte_carlo_samples:
            say("tolerance Monte Carlo")
            mark = len(b.body)
            try:
                from circuitlab.report.yield_section import monte_carlo_section

                monte_carlo_section(b, samples=int(monte_carlo_samples), seed=int(monte_carlo_seed))
            except ImportError:
                del b.body[mark:]
                b.notes.append("The tolerance module is not available: the Monte Carlo histogram is omitted.")
        if transient and design.io.envelope and design.io.input:
            say("transient burst")
            mark = len(b.body)
            try:
                _transient_section(b, frequency, response)
            except Exception as error:  # noqa: BLE001 - an optional section must not sink the report
                del b.body[mark:]
                b.notes.append(f"The envelope response to a burst was not computed: the transient analysis "
                               f"failed ({type(error).__name__}: {error}).")

    if b.notes:
        b.body.append(html.heading("Notes", anchor="notes"))
        b.body.append("<ul>" + "".join(f"<li>{html.escape(n)}</li>" for n in b.notes) + "</ul>")
    seconds = time.perf_counter() - started
    from circuitlab import __version__

    b.body.append(html.paragraph(f"Generated by circuitlab {__version__} with the built-in engine in "
                                 f"{seconds:.1f} s.", css_class="note"))
    say("writing report.html")
    page = html.render_page(f"circuitlab report: {board.name}", b.body)
    html_path = b.write_text("report.html", page)
    return ReportResult(folder=folder, html=html_path, figures=dict(b.figures), files=tuple(b.files),
                        notes=tuple(b.notes), seconds=time.perf_counter() - started, schematic=schematic)
