"""The slip stage as a simulatable model: :func:`slip_stage`, :class:`SlipStage`.

The linear block from the input source to the rectifier input plus the diode
+ ``R || C`` envelope detector of the netlist (:data:`THESIS_SLIP_STAGE_NETLIST`
by default), simulated sample by sample or in the transient engine
(:class:`SlipStageResult`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from circuitlab.analysis.results_export import dataframe, exact_csv_text, json_safe, write_csv
from circuitlab.data_classes import dataclass
from circuitlab.dsp.blocks.block import AnalogBlock
from circuitlab.dsp.blocks.extract import _as_circuit, analog_block
from circuitlab.dsp.discretize import DiscreteFilter, DiscretizationErrorReport
from circuitlab.dsp.envelope import DiodeModel, EnvelopeDetector, EnvelopeResult, EnvelopeState
from circuitlab.errors import SpecificationError, warn_numerical
from circuitlab.io.designs import designs_path
from circuitlab.netlist import registry

__all__ = [
    "SlipStage",
    "SlipStageResult",
    "THESIS_SLIP_STAGE_NETLIST",
    "slip_stage",
]


#: The slip stage of thesis sec. 4.4.2 with the values that reproduce its numbers:
#: fc1 = 1061 Hz, f2 = 670 Hz, zeta = 0.505, G = 1 + R5/R4 = 67.7, TL074 op-amps,
#: 1N4148 half-wave rectifier into R6 || C6 = 100 kOhm || 100 nF (tau = 10 ms).
#: The netlist of ``designs/slip_stage`` itself (one copy: the design folder is its source).
#: In a checkout it is ``designs/slip_stage/slip_stage.cir``, installed the wheel's copy of it.
THESIS_SLIP_STAGE_NETLIST = designs_path("slip_stage/slip_stage.cir")


@dataclass(frozen=True, eq=False)
class SlipStageResult:
    """Output of :meth:`SlipStage.simulate`.

    Attributes
    ----------
    filtered
        Rectifier input (the linear block's output), ``(n_channels, n_samples)``.
    envelope
        The envelope (capacitor voltage) as an :class:`~circuitlab.dsp.envelope.EnvelopeResult`.
    filter
        The discrete equivalent of the linear block that was used (``engine="discrete"``;
        ``None`` with the transient engine).
    error_report
        Discrete versus analog response of the block over ``band`` (``None`` with the
        transient engine).
    fs
        Simulation rate (Hz).
    notes
        What was simulated and any limit reached (op-amp swing, slew rate).
    engine
        ``"discrete"`` or ``"tran"``.
    """

    filtered: NDArray[np.float64]
    envelope: EnvelopeResult
    filter: DiscreteFilter | None
    error_report: DiscretizationErrorReport | None
    fs: float
    notes: tuple[str, ...] = ()
    engine: str = "discrete"

    def sampled(self, fs: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Envelope sampled at ``fs`` (an integer divisor of the simulation rate): ``(time, values)``."""
        return self.envelope.sampled(fs)

    def _columns(self) -> dict[str, Any]:
        n = self.filtered.shape[0]
        columns: dict[str, Any] = {"time_s": self.envelope.time}
        columns.update({f"filtered_ch{i + 1}": self.filtered[i] for i in range(n)})
        columns.update({f"envelope_ch{i + 1}": self.envelope.output[i] for i in range(n)})
        return columns

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary: ``engine``, ``fs``, ``notes``, the :meth:`to_csv` columns, the error maxima."""
        report = self.error_report
        maxima = None if report is None else {"max_magnitude_error_db": report.max_magnitude_error_db,
                                              "max_phase_error_deg": report.max_phase_error_deg}
        return json_safe({"engine": self.engine, "fs": self.fs, "notes": list(self.notes),
                          "time_s": self.envelope.time, "filtered": self.filtered,
                          "envelope": self.envelope.output, "error_report": maxima})

    def to_csv(self, path: str | Path | None = None, *, inputs: Sequence[str | Path] = ()) -> str:
        """CSV ``time_s,filtered_ch1,...,envelope_ch1,...`` (exact); atomic to ``path``, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def plot(self, ax: Any = None, *, channel: int = 0) -> Any:
        """Rectifier input and envelope of one channel (:func:`~circuitlab.figures.transient_figure`); the Figure."""
        from circuitlab.figures import transient_figure

        return transient_figure(self.envelope.time, {"rectifier input": self.filtered[channel],
                                                     "envelope": self.envelope.output[channel]},
                                sampled="envelope", ax=ax, title=f"slip stage ({self.engine}), channel {channel + 1}")


@dataclass(frozen=True, eq=False)
class SlipStage:
    """The analog slip stage: a linear block feeding a diode + ``R || C`` envelope.

    Attributes
    ----------
    block
        Input -> rectifier input (linear, rad/s ZPK).
    detector
        Rectifier and envelope (``R6``, ``C6``, diode model).
    rectifier_input, envelope_node
        Node names (``envelope_node`` is ``None`` when the netlist stops at the filter).
    opamp_limits
        Smallest output swing (V) and slew rate (V/s) among the op-amps
        (``{"vomax": .., "vomin": .., "slew_rate": ..}``; empty for ideal ones).
    description
        Where the stage came from.
    circuit
        The flattened circuit (for ``simulate(engine="tran")``), or ``None``.
    source
        The input source of the circuit (``None``: its only independent voltage source).
    """

    block: AnalogBlock
    detector: EnvelopeDetector
    rectifier_input: str = "out"
    envelope_node: str | None = "env"
    opamp_limits: Mapping[str, float] = field(default_factory=dict)
    description: str = ""
    circuit: Any = field(default=None, repr=False)
    source: str | None = None

    def with_rectifier(self, rectifier: str, **options: Any) -> SlipStage:
        """The same stage with another rectifier (``"diode"``, ``"ideal_drop"``, ``"precision"``)."""
        from dataclasses import replace

        return replace(self, detector=replace(self.detector, rectifier=rectifier, **options))

    def filter_for(self, fs: float, *, method: str = "tustin", prewarp: float | None = None,
                   check: bool = False) -> DiscreteFilter:
        """Discrete equivalent of the linear block at ``fs``."""
        return self.block.discretize(fs, method=method, prewarp=prewarp, check=check)

    def simulate(
        self,
        x: ArrayLike,
        fs: float,
        *,
        method: str = "tustin",
        prewarp: float | None = None,
        band: tuple[float, float] = (1.0, 10e3),
        state: EnvelopeState | None = None,
        max_error_db: float = 0.1,
        engine: str = "discrete",
    ) -> SlipStageResult:
        """Run the stage over input samples ``x`` taken at ``fs``.

        ``engine="discrete"`` (default): the linear block runs as its discrete
        equivalent at ``fs`` (Tustin by default); a
        :class:`~circuitlab.errors.NumericalWarning` says when its response
        differs from the analog one by more than ``max_error_db`` over
        ``band`` (clipped to 0.45 fs) -- use a higher ``fs``.  Its output is
        clipped to the op-amp swing, then the diode + RC envelope model runs
        sample by sample at ``fs``.

        ``engine="tran"``: the whole netlist (op-amp slew and swing, diode
        with its capacitances) runs in :func:`circuitlab.analysis.tran.transient`
        with ``x`` as a PWL source (linear between samples, maximum step
        ``1/fs``), and the rectifier input and envelope are read back at the
        sample times.  About a hundred times slower.

        Parameters
        ----------
        x
            Stage input in V, ``(n_samples,)`` or ``(n_channels, n_samples)``.
        fs
            Sampling rate of ``x`` (the simulation rate), Hz.
        method, prewarp
            Discretization of the linear block.
        band
            Band (Hz) of the error report.
        state
            Envelope state to continue from (the filter always starts at rest;
            discrete engine only).
        max_error_db
            Faithfulness limit for the warning.
        engine
            ``"discrete"`` or ``"tran"``.
        """
        data = np.asarray(x, dtype=float)
        if data.ndim == 1:
            data = data[None, :]
        if data.ndim != 2:
            raise SpecificationError(f"x must be 1-D or 2-D, got shape {data.shape}")
        if not np.all(np.isfinite(data)):
            raise SpecificationError("x contains NaN or infinite samples")
        fs = float(fs)
        if engine == "tran":
            return self._simulate_transient(data, fs)
        if engine != "discrete":
            raise SpecificationError(f"unknown engine {engine!r}: use 'discrete' or 'tran'")
        filt = self.filter_for(fs, method=method, prewarp=prewarp, check=False)
        f_lo, f_hi = float(band[0]), min(float(band[1]), 0.45 * fs)
        if not f_lo < f_hi:
            raise SpecificationError(f"band {band} is empty below 0.45 fs = {0.45 * fs:g} Hz")
        report = filt.error_report(band=(f_lo, f_hi))
        notes = [f"linear block as its {method} equivalent at {fs:g} Hz: {report.summary()}"]
        if report.max_magnitude_error_db > max_error_db:
            warn_numerical(
                f"the {method} equivalent at fs = {fs:g} Hz differs from the analog block by up to "
                f"{report.max_magnitude_error_db:.3g} dB over {f_lo:g}-{f_hi:g} Hz (limit {max_error_db} dB) "
                "because the rate is too low for its corners; simulate at a higher rate"
            )
        filtered = filt.filter(data, axis=-1)
        limits = self.opamp_limits
        if limits:
            slope = float(np.max(np.abs(np.diff(filtered, axis=-1)), initial=0.0)) * fs
            rate = limits.get("slew_rate", math.inf)
            if slope > 0.5 * rate:
                notes.append(f"rectifier input slews at {slope:.3g} V/s, near the op-amp slew rate "
                             f"{rate:.3g} V/s (not in the linear model)")
        filtered, clip_note = self.clip_to_swing(filtered)
        if clip_note:
            notes.append(clip_note)
        filtered.setflags(write=False)
        envelope = self.detector.simulate(filtered, fs, state=state)
        return SlipStageResult(filtered=filtered, envelope=envelope, filter=filt, error_report=report,
                               fs=fs, notes=tuple(notes))

    def _simulate_transient(self, data: NDArray[np.float64], fs: float) -> SlipStageResult:
        from circuitlab.analysis.tran import transient

        if self.circuit is None:
            raise SpecificationError("engine='tran' needs the stage's circuit (build it with slip_stage)")
        source = self.source
        if source is None:
            sources = [f.path for f in self.circuit.elements if registry.is_a(f.element, registry.VOLTAGE_SOURCE)]
            if len(sources) != 1:
                raise SpecificationError(
                    f"engine='tran' needs source= to name the input among {', '.join(sources) or 'no sources'}")
            source = sources[0]
        t = np.arange(data.shape[1]) / fs
        nodes = [self.rectifier_input] + ([self.envelope_node] if self.envelope_node else [])
        filtered = np.empty_like(data)
        envelope = np.empty_like(data)
        points = 0
        for c in range(data.shape[0]):
            result = transient(self.circuit, stop=float(t[-1]), step=1.0 / fs, nodes=nodes,
                               waveforms={source: (t, data[c])})
            points += result.time.size
            filtered[c] = np.interp(t, result.time, result.voltage(self.rectifier_input))
            if self.envelope_node:
                envelope[c] = np.interp(t, result.time, result.voltage(self.envelope_node))
        if self.envelope_node and self.detector.rectifier == "diode":
            v = envelope[:, -1].copy()
            final = EnvelopeState(capacitor_voltage=v, junction_voltage=np.full_like(v, np.nan),
                                  net_current=np.full_like(v, np.nan))
            envelope.setflags(write=False)
            env_result = EnvelopeResult(output=envelope, fs=fs, final_state=final, detector=self.detector)
        else:
            env_result = self.detector.simulate(filtered, fs)
        filtered.setflags(write=False)
        notes = (f"whole netlist in circuitlab.analysis.tran.transient ({points} time points for "
                 f"{data.shape[0]} channel(s)), read back at {fs:g} Hz",)
        return SlipStageResult(filtered=filtered, envelope=env_result, filter=None, error_report=None,
                               fs=fs, notes=notes, engine="tran")

    def clip_to_swing(self, y: ArrayLike) -> tuple[NDArray[np.float64], str]:
        """Clip a rectifier-input signal to the op-amps' output swing.

        The linear model does not saturate; the last op-amp's output does
        (``VOMIN``..``VOMAX`` of the library model, e.g. +/-13.5 V for the
        TL074 at +/-15 V).  Returns the clipped copy and a note ("" when
        nothing was clipped or the op-amps have no swing limit).
        """
        values = np.array(y, dtype=float)
        low = self.opamp_limits.get("vomin", -math.inf)
        high = self.opamp_limits.get("vomax", math.inf)
        outside = (values > high) | (values < low)
        if not outside.any():
            return values, ""
        share = float(outside.mean())
        np.clip(values, low, high, out=values)
        return values, (f"rectifier input clipped to the op-amp swing {low:g}..{high:g} V in "
                        f"{100 * share:.3g} % of the samples (the linear model does not saturate)")

    def summary(self) -> str:
        """Multi-line description of the stage."""
        d = self.detector
        lines = [f"slip stage{': ' + self.description if self.description else ''}",
                 self.block.summary(),
                 f"rectifier: {d.rectifier} into R = {d.resistance:g} ohm || C = {d.capacitance:g} F "
                 f"(tau = {d.time_constant * 1e3:.3g} ms)"]
        if d.rectifier == "diode":
            m = d.diode
            lines.append(f"  diode: IS = {m.saturation_current:g} A, N = {m.emission_coefficient:g}, "
                         f"RS = {m.series_resistance:g} ohm (charge storage not modelled)")
        return "\n".join(lines)


def _diode_from_model(flat: Any, element: Any) -> DiodeModel:
    """Shockley parameters of a diode instance from its ``.model`` card."""
    from circuitlab.analysis.nonlinear import circuit_env
    from circuitlab.models.diodes import diode_model

    area = float(element.values.get("area", 1.0) or 1.0)
    model = diode_model(flat.circuit, element.element.model, element=element.path, env=circuit_env(flat.circuit))
    return DiodeModel.from_model(model, area=area)


def _located(flat: Any, flat_element: Any) -> dict[str, Any]:
    """``source``, ``line`` and ``element`` of a flat element's card, for a refusal about it."""
    origin = flat_element.origin
    return {"source": origin.source if origin and origin.source else flat.circuit.source,
            "line": origin.line if origin else None, "element": flat_element.path}


def _envelope_load(flat: Any, node: str, diode_path: str) -> tuple[float, float]:
    """``R`` and ``C`` from ``node`` to ground (parallel combination), refusing anything else."""

    index = flat.node(node)
    resistances: list[float] = []
    capacitance = 0.0
    for element in flat.elements:
        if element.path.lower() == diode_path.lower():
            continue
        indices = [flat.node(n) for n in element.nodes]
        if index not in indices:
            continue
        others = [i for i in indices if i != index]
        kind = element.element
        if not (registry.is_a(kind, registry.RESISTOR, registry.CAPACITOR) and len(others) == 1 and others[0] == -1):
            raise SpecificationError(
                f"envelope node {node} has {element.path} besides R || C to ground; the sample-by-sample "
                "model covers a diode into a parallel R || C only", element=element.path)
        value = float(element.values["value"])
        if registry.is_a(kind, registry.RESISTOR):
            resistances.append(value)
        else:
            capacitance += value
    if not resistances or capacitance <= 0:
        diode = next(f for f in flat.elements if f.path.lower() == diode_path.lower())
        raise SpecificationError(f"envelope node {node} needs both a resistor and a capacitor to ground",
                                 **_located(flat, diode))
    resistance = resistances[0] if len(resistances) == 1 else 1.0 / sum(1.0 / r for r in resistances)
    return resistance, capacitance


def slip_stage(
    circuit: Any = None,
    *,
    source: str | None = None,
    rectifier_input: str | None = None,
    rectifier: str = "diode",
    resistance: float | None = None,
    capacitance: float | None = None,
    values: Mapping[str, Any] | None = None,
    ideal_opamps: bool = False,
) -> SlipStage:
    """The slip stage of a netlist as a :class:`SlipStage`.

    Parameters
    ----------
    circuit
        Netlist (Circuit, path or text); default :data:`THESIS_SLIP_STAGE_NETLIST`.
        With one diode, its anode is the rectifier input and the ``R || C`` at
        its cathode the envelope; without a diode the netlist is the filter
        only (give ``rectifier_input``, default ``"out"``) and the envelope is
        the thesis default 1N4148 into 100 kOhm || 100 nF.
    source
        Input source (default: the netlist's AC sources).
    rectifier_input
        Node feeding the rectifier (only for netlists without a diode).
    rectifier
        ``"diode"`` (Shockley model of the netlist's diode), ``"ideal_drop"``
        or ``"precision"`` (op-amp rectifier, no drop).
    resistance, capacitance
        Override R6 and C6.
    values, ideal_opamps
        As for :func:`analog_block`.

    Raises
    ------
    circuitlab.errors.CircuitlabError
        For more than one diode, a rectifier input that depends on the diode
        (the model needs it driven by an op-amp output), or an envelope node
        with anything but R || C.
    """
    from circuitlab.analysis.linear import prepare

    text_default = circuit is None
    circuit = _as_circuit(THESIS_SLIP_STAGE_NETLIST if text_default else circuit)
    flat = prepare(circuit, values=values, ideal_opamps=ideal_opamps)
    diodes = [f for f in flat.elements if registry.is_diode(f.element)]
    if len(diodes) > 1:
        raise SpecificationError(
            f"the slip-stage model has one half-wave rectifier diode; found {len(diodes)} "
            f"({', '.join(d.path for d in diodes)})", **_located(flat, diodes[1]))
    if diodes:
        diode = diodes[0]
        anode, cathode = diode.nodes
        if rectifier_input is not None and flat.node(rectifier_input) != flat.node(anode):
            raise SpecificationError(f"rectifier_input {rectifier_input} is not the anode {anode} of {diode.path}",
                                     **_located(flat, diode))
        r6, c6 = _envelope_load(flat, cathode, diode.path)
        detector = EnvelopeDetector(resistance=r6, capacitance=c6, rectifier=rectifier,  # type: ignore[arg-type]
                                    diode=_diode_from_model(flat, diode))
        node, envelope_node = anode, cathode
    else:
        node = rectifier_input or "out"
        envelope_node = None
        detector = EnvelopeDetector(rectifier=rectifier)  # type: ignore[arg-type]
    if resistance is not None or capacitance is not None:
        from dataclasses import replace

        detector = replace(detector, resistance=float(resistance or detector.resistance),
                           capacitance=float(capacitance or detector.capacitance))
    block = analog_block(flat, node, source=source)
    if diodes and not any("independent" in note for note in block.notes):
        raise SpecificationError(
            f"the rectifier input {node} depends on {diodes[0].path}: the sample-by-sample model needs "
            "it driven by a low-impedance (op-amp) output", **_located(flat, diodes[0]))
    limits: dict[str, float] = {}
    for element in flat.elements:
        if registry.is_opamp(element.element) and element.element.level == "limited":
            v = element.values
            limits["vomax"] = min(limits.get("vomax", math.inf), float(v.get("vomax", math.inf)))
            limits["vomin"] = max(limits.get("vomin", -math.inf), float(v.get("vomin", -math.inf)))
            limits["slew_rate"] = min(limits.get("slew_rate", math.inf), float(v.get("sr", math.inf)))
    description = "thesis sec. 4.4.2 values (designs/slip_stage)" if text_default else (
        getattr(flat.circuit, "title", "") or "netlist")
    return SlipStage(block=block, detector=detector, rectifier_input=node, envelope_node=envelope_node,
                     opamp_limits=limits, description=description, circuit=flat, source=source)
