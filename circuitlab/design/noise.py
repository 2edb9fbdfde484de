"""The noise of a design at its output, over its band of interest, for reports.

:func:`noise_section` runs :func:`circuitlab.analysis.noise.noise_analysis` at the
design's output (``[io] output``), referred to its input source (``[io] input``), on a
grid a decade beyond ``[spec] band_hz`` each side, and integrates over the band.  The
returned :class:`NoiseSection` has the numbers a report shows (integrated output and
input-referred noise, the top contributors), a density plot and a CSV export.

With an ADC (``[adc]`` of design.toml, :mod:`circuitlab.design.adc`, or ``adc_lsb_v=``) the
noise at the node it samples (``[io] sampled``: the output unless an envelope or another node is
named) is compared with the LSB and with the quantization noise ``LSB/sqrt(12)``: how many LSB
rms the analog noise is, and which of the two dominates the converted signal's noise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from circuitlab.analysis.noise import noise_analysis
from circuitlab.analysis.results_export import json_safe
from circuitlab.analysis.results_noise import NoiseResult
from circuitlab.data_classes import dataclass
from circuitlab.design.adc import Adc
from circuitlab.design.model import Design
from circuitlab.errors import AnalysisError, CircuitlabError

__all__ = ["NoiseSection", "noise_section"]


@dataclass(frozen=True)
class NoiseSection:
    """Noise of a design over its band (see :func:`noise_section`).

    Attributes
    ----------
    design
        The design's name.
    result
        The full :class:`~circuitlab.analysis.results_noise.NoiseResult`.
    band_hz
        ``(low, high)`` of the integration.
    output_rms_v
        Integrated output noise over the band (V rms).
    input_rms
        Integrated input-referred noise (V or A rms; ``None`` without an input source).
    top
        ``(source label, V rms, share of the output power)`` of the largest contributors.
    adc_lsb_v
        The ADC LSB (V) compared with, or ``None``.
    notes
        What was approximated.
    adc
        The design's ``[adc]`` (None when only ``adc_lsb_v`` was given, or no ADC).
    adc_node
        The node the ADC samples (``[io] sampled``), or ``None`` without an LSB.
    adc_rms_v
        Integrated noise at ``adc_node`` over the band (V rms; the output's when it is the
        output), or ``None`` without an LSB.
    """

    design: str
    result: NoiseResult
    band_hz: tuple[float, float]
    output_rms_v: float
    input_rms: float | None
    top: tuple[tuple[str, float, float], ...]
    adc_lsb_v: float | None = None
    notes: tuple[str, ...] = ()
    adc: Adc | None = None
    adc_node: str | None = None
    adc_rms_v: float | None = None

    @property
    def lsb_fraction(self) -> float | None:
        """Integrated noise at the ADC's node in LSBs (rms), or ``None`` without an LSB."""
        return None if self.adc_lsb_v is None else self._adc_noise_v / self.adc_lsb_v

    @property
    def quantization_rms_v(self) -> float | None:
        """The quantization noise ``LSB / sqrt(12)`` (V rms), or ``None`` without an LSB."""
        return None if self.adc_lsb_v is None else self.adc_lsb_v / math.sqrt(12)

    @property
    def below_lsb(self) -> bool | None:
        """Whether the noise at the ADC's node is below the quantization noise ``LSB / sqrt(12)``."""
        return None if self.adc_lsb_v is None else self._adc_noise_v < self.quantization_rms_v

    @property
    def dominant(self) -> str | None:
        """``"quantization"`` or ``"analog"``: the larger noise of the converted signal (None without an LSB)."""
        if self.adc_lsb_v is None:
            return None
        return "quantization" if self.below_lsb else "analog"

    @property
    def _adc_noise_v(self) -> float:
        return self.output_rms_v if self.adc_rms_v is None else self.adc_rms_v

    def adc_line(self) -> str | None:
        """One sentence comparing the analog noise at the ADC's input with its LSB (None without one)."""
        if self.adc_lsb_v is None:
            return None
        from circuitlab.values import format_engineering as fmt

        node = self.adc_node or self.result.node
        converter = f"the {self.adc.describe()} ADC" if self.adc is not None else "the ADC"
        quantization = self.quantization_rms_v
        noise = self._adc_noise_v
        ratio = noise / quantization
        verdict = (f"the quantization noise dominates (analog noise {ratio:.3g}x of it)" if ratio < 1 else
                   f"the analog noise dominates ({ratio:.3g}x the quantization noise)")
        return (f"analog noise at V({node}), {converter}'s input: {fmt(noise, 'V', digits=3)} rms = "
                f"{self.lsb_fraction:.3g} LSB rms (LSB {fmt(self.adc_lsb_v, 'V', digits=3)}, quantization "
                f"noise LSB/sqrt(12) = {fmt(quantization, 'V', digits=3)} rms): {verdict}")

    def summary_lines(self) -> list[str]:
        """Plain-text lines: totals, contributors, the LSB comparison and notes."""
        from circuitlab.values import format_engineering as fmt

        low, high = self.band_hz
        lines = [f"output noise V({self.result.node}) over {low:g} Hz .. {high:g} Hz: "
                 f"{fmt(self.output_rms_v, 'V', digits=3)} rms"]
        if self.input_rms is not None:
            lines.append(f"input-referred ({self.result.source}): {fmt(self.input_rms, self.result.input_unit, digits=3)} rms")
        for label, rms, share in self.top:
            lines.append(f"{label}: {fmt(rms, 'V', digits=3)} rms ({100 * share:.1f} % of the power)")
        if self.adc_lsb_v is not None:
            lines.append(self.adc_line())
        lines += [f"note: {note}" for note in self.notes]
        return lines

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary (the result's :meth:`~NoiseResult.to_dict` plus the LSB comparison)."""
        summary = self.result.to_dict(self.band_hz)
        summary.update({"design": self.design, "top": [list(row) for row in self.top],
                        "adc_lsb_v": self.adc_lsb_v, "lsb_fraction": self.lsb_fraction,
                        "adc": None if self.adc is None else {"bits": self.adc.bits,
                                                              "full_scale_v": self.adc.full_scale_v},
                        "adc_node": self.adc_node, "adc_rms_v": self.adc_rms_v,
                        "quantization_rms_v": self.quantization_rms_v, "dominant": self.dominant,
                        "notes": list(self.notes)})
        return json_safe(summary)

    def to_csv(self, path: Any = None, *, inputs: Sequence[Any] = ()) -> str:
        """The densities as CSV (:meth:`NoiseResult.to_csv`); atomic when ``path`` is given, never onto ``inputs``."""
        return self.result.to_csv(path, inputs=inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return self.result.to_dataframe()

    def plot(self, ax: Any = None, *, top: int = 5) -> Any:
        """Output density and the largest contributors, the band shaded; returns the figure."""
        from circuitlab.figures import noise_density_figure

        result = self.result
        labels = [label for label, _, _ in self.top[:top]]
        import numpy as np

        curves = {label: np.sqrt(result.contributions[result.sources.index(label)]) for label in labels}
        return noise_density_figure(result.frequency, result.output_density, curves, band=self.band_hz,
                                    title=f"{self.design}: output noise at V({result.node})", ax=ax)


def noise_section(design: Design, *, band: tuple[float, float] | None = None, adc_lsb_v: float | None = None,
                  top: int = 5, points_per_decade: int = 50) -> NoiseSection:
    """Noise of ``design`` at its output over ``band`` (default ``[spec] band_hz``).

    Parameters
    ----------
    design
        A loaded design (``[io] output``; ``[io] input`` to refer the noise to the input).
    band
        ``(low, high)`` in Hz; default the design's ``[spec] band_hz``.
    adc_lsb_v
        ADC LSB (V) to compare the integrated noise at ``[io] sampled`` with; default the
        LSB of the design's ``[adc]`` (none: no comparison).
    top
        How many contributors to keep.
    points_per_decade
        Grid density (the grid spans a decade beyond the band each side).

    Raises
    ------
    circuitlab.errors.AnalysisError
        Without a band (neither ``band`` nor ``[spec] band_hz``).
    """
    band = band if band is not None else design.spec.band_hz
    if band is None:
        raise AnalysisError("the noise section needs a band: give band= or [spec] band_hz", source=str(design.source))
    low, high = float(band[0]), float(band[1])
    if adc_lsb_v is not None and not adc_lsb_v > 0:
        raise AnalysisError(f"adc_lsb_v must be > 0 (got {adc_lsb_v})")
    adc = design.adc if adc_lsb_v is None else None
    if adc is not None:
        adc_lsb_v = adc.lsb_v
    notes: list[str] = []
    if not 0 <= low < high:
        raise AnalysisError(f"the noise band must be 0 <= low < high (got {low:g} .. {high:g} Hz)")
    if low == 0:  # a DC design: 1/f noise is not integrable down to 0 Hz, start 4 decades below the top
        low = high * 1e-4
        notes.append(f"integrated from {low:g} Hz (the band starts at DC)")
    options = dict(source=design.io.input, fstart=low / 10, fstop=high * 10,
                   points_per_decade=points_per_decade)
    result = _noise_at(design, design.io.output, options, notes)
    notes += list(result.notes)
    input_rms = result.integrated_input((low, high)) if result.gain is not None else None
    output_rms = result.integrated_output((low, high))
    adc_node = adc_rms = None
    if adc_lsb_v is not None:
        adc_node = design.io.sampled_node
        if adc_node.lower() == design.io.output.lower():
            adc_rms = output_rms
        else:
            adc_rms = _noise_at(design, adc_node, options, notes).integrated_output((low, high))
            rectifiers = design.diode_names()
            if rectifiers:
                from circuitlab.errors import warn_numerical
                from circuitlab.values import format_engineering as fmt

                why = (f"the noise at V({adc_node}), behind the rectifier {', '.join(rectifiers)}, is the "
                       "small-signal noise at the diodes' DC operating point, not the noise the rectified "
                       f"signal carries; the {fmt(output_rms, 'V', digits=3)} rms at V({design.io.output}) "
                       "bounds it from above")
                notes.append(why)
                warn_numerical(f"{design.name}: {why}")
    return NoiseSection(design=design.name, result=result, band_hz=(low, high),
                        output_rms_v=output_rms, input_rms=input_rms,
                        top=tuple(result.top_contributors((low, high), count=top)), adc_lsb_v=adc_lsb_v,
                        notes=tuple(dict.fromkeys(notes)), adc=adc, adc_node=adc_node, adc_rms_v=adc_rms)


def _noise_at(design: Design, node: str, options: dict[str, Any], notes: list[str]) -> NoiseResult:
    """Noise at ``node`` of the design; of its linear view when the diodes' operating point fails."""
    try:
        return noise_analysis(design.circuit, node=node, **options)
    except CircuitlabError:
        linear = design.linear_circuit()
        if linear is design.circuit:
            raise
        # as the checks do: the circuit with its rectifier diodes replaced by their linear view
        notes.append("noise of the circuit without its rectifier diodes (their operating point did not solve)")
        return noise_analysis(linear, node=node, **options)
