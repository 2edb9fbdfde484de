"""Shared computations of the design-rule checks (built once per run).

A :class:`CheckContext` holds the design, its linear view (rectifier diodes
opened, see :meth:`Design.linear_circuit`), the flattened circuit with the
real op-amp models and with ideal ones, AC solutions over the band of
interest and the DC operating point(s).  Every check reads from it, so a
run of all checks solves each system once.
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import Any

import numpy as np

from circuitlab.analysis.linear import prepare, solve_stacked
from circuitlab.analysis.mna import assemble
from circuitlab.data_classes import dataclass
from circuitlab.design.channels import channel_design, channel_of, channels, rectifier_diodes
from circuitlab.design.model import Design
from circuitlab.errors import AnalysisError, DesignError
from circuitlab.models.opamp_parts import OpAmpPart, limits_at, lookup_part
from circuitlab.netlist import registry
from circuitlab.netlist.circuit import FlatCircuit, FlatElement

__all__ = ["CheckContext", "OpAmpInfo", "LIBRARY_RAILS_V"]

#: Supply rails at which the TL074's swing and common-mode figures are specified (each part of
#: the op-amp library names its own: :attr:`OpAmpPart.reference_rails_v`).
LIBRARY_RAILS_V = (-15.0, 15.0)


@dataclass(frozen=True)
class OpAmpInfo:
    """An op-amp of the flat circuit with its model values and rail-adjusted limits.

    ``given`` names the parameters the netlist instance sets itself: those are
    absolute limits at the design's rails and are used unchanged.  The other
    limits of a part of the op-amp library (:mod:`circuitlab.models.opamp_parts`)
    are the design's rails minus the part's headroom from each rail, so a
    rail-to-rail part gives a sensible range at any supply.
    """

    path: str
    model: str
    level: str
    inp: str
    inn: str
    out: str
    values: dict[str, float]
    rails: tuple[float, float] | None
    given: frozenset[str] = frozenset()
    #: how the figures were measured from a macromodel ([parts.opamps] table), or None
    measured: str | None = None

    @property
    def figures_note(self) -> str:
        """A sentence for findings when the figures were measured from a macromodel, else ``""``."""
        return f" ({self.measured[0].upper()}{self.measured[1:]}.)" if self.measured else ""

    def _adjusted(self, key_low: str, key_high: str) -> tuple[float, float] | None:
        if key_low not in self.values or key_high not in self.values:
            return None
        low, high = float(self.values[key_low]), float(self.values[key_high])
        part = lookup_part(self.model)
        if self.rails is not None and part is not None and not {key_low, key_high} <= self.given:
            limits = {k.lower(): v for k, v in limits_at(part, self.rails, where=self.path).items()}
            low = low if key_low in self.given else limits[key_low]
            high = high if key_high in self.given else limits[key_high]
        if not low < high:
            what = "output swing" if key_low == "vomin" else "input common-mode range"
            raise DesignError(f"the {what} {low:g} V .. {high:g} V of {self.model} is empty at the rails "
                              f"{self.rails}: check {key_low.upper()}/{key_high.upper()} and [spec] rails_v",
                              element=self.path)
        return low, high

    @property
    def part(self) -> OpAmpPart | None:
        """The op-amp library part of this model (``None`` for the generic models)."""
        return lookup_part(self.model)

    @property
    def swing(self) -> tuple[float, float] | None:
        """(VOMIN, VOMAX) at the design's rails, or ``None`` for models without a swing limit."""
        return self._adjusted("vomin", "vomax")

    @property
    def common_mode(self) -> tuple[float, float] | None:
        """(VCMMIN, VCMMAX) at the design's rails, or ``None``."""
        return self._adjusted("vcmmin", "vcmmax")


class CheckContext:
    """Everything the checks share for one design."""

    def __init__(self, design: Design) -> None:
        self.design = design
        self.spec = design.spec
        self.io = design.io
        self.linear = design.linear_circuit()
        self.notes: list[str] = []

    # ---------------------------------------------------------------- flat
    @cached_property
    def flat(self) -> FlatCircuit:
        return prepare(self.linear)

    @cached_property
    def flat_ideal(self) -> FlatCircuit:
        return prepare(self.linear, ideal_opamps=True)

    @cached_property
    def flat_open(self) -> FlatCircuit:
        """Every diode opened (also those of precision rectifiers): the envelope's discharge network."""
        return prepare(self.design.linear_circuit(conducting_precision=False))

    @cached_property
    def opamps(self) -> tuple[OpAmpInfo, ...]:
        result = []
        for flat in self.flat.opamps():
            element = flat.element
            values = {k.lower(): float(v) for k, v in flat.values.items() if np.ndim(v) == 0}
            given = frozenset(name.lower() for name, _ in element.parameters)
            macromodel = self.design.parts.macromodels.get(flat.path)
            model = macromodel.subcircuit if macromodel is not None else element.model
            result.append(OpAmpInfo(flat.path, model, element.level, *flat.nodes, values=values,
                                    rails=self.spec.rails_v, given=given,
                                    measured=macromodel.note if macromodel is not None else None))
        return tuple(result)

    def scoped(self, kind: str, path: str | None) -> FlatCircuit:
        """The flat circuit (``kind`` ``"real"``, ``"ideal"`` or ``"open"``) that an AC solve about ``path`` needs.

        Channels of a hierarchical design meet only at ground, so a source, an
        op-amp or a node of one channel is solved on that channel alone (same
        flattened names, a matrix 1/N the size); a flat design uses the whole circuit.
        """
        channel = self.channel_of(path) if (path and self.channels) else None
        if channel is None:
            return {"real": self.flat, "ideal": self.flat_ideal, "open": self.flat_open}[kind]
        cache = self.__dict__.setdefault("_scoped", {})
        key = (kind, channel.instance)
        if key not in cache:
            design = channel_design(self.design, channel)
            linear = design.linear_circuit(conducting_precision=kind != "open")
            cache[key] = prepare(linear, ideal_opamps=kind == "ideal")
        return cache[key]

    @cached_property
    def rectifiers(self) -> dict[str, str | None]:
        """Rectifier diodes of the flattened circuit (``X3.D1``) -> op-amp of their precision loop or ``None``."""
        return rectifier_diodes(self.design.circuit)

    @cached_property
    def channels(self):
        """The design's channels (:func:`circuitlab.design.channels.channels`; empty for a flat design)."""
        return channels(self.design)

    def channel_of(self, path: str):
        """The channel holding flattened element or node ``path`` (``X3.D1``, ``env3``), or ``None``."""
        found = channel_of(self.channels, path)
        if found is None:
            # a top-level node at a channel's ports (out3, env3): the channel whose elements touch it
            key = path.lower()
            for flat in self.flat.elements:
                if key in (n.lower() for n in flat.nodes):
                    found = channel_of(self.channels, flat.path)
                    if found is not None:
                        break
        return found

    def source_for(self, path: str) -> str | None:
        """The input source exciting ``path``: its channel's (by role), else ``[io] input``."""
        channel = self.channel_of(path) if self.channels else None
        return channel.input if channel is not None and channel.input else self.io.input

    @property
    def has_ac_input(self) -> bool:
        """Whether the design names an input source (``[io] input``) for the AC checks."""
        return self.io.input is not None

    # ---------------------------------------------------------------- AC
    @cached_property
    def band_grid(self) -> np.ndarray:
        """Frequencies over the band of interest (50 per decade, both edges included)."""
        from circuitlab.analysis.ac import frequency_grid

        if self.spec.band_hz is None:
            raise AnalysisError("no [spec] band_hz")
        low, high = self.spec.band_hz
        low = max(low, min(1.0, high / 10))
        return frequency_grid(low, high, 50)

    def _solve(self, flat: FlatCircuit, rhs: np.ndarray, frequencies: np.ndarray) -> np.ndarray:
        system = assemble(flat)
        omega = 2 * np.pi * np.asarray(frequencies, dtype=float)
        matrices = system.G[None, :, :] + 1j * omega[:, None, None] * system.C[None, :, :]
        return solve_stacked(matrices, np.broadcast_to(rhs, matrices.shape[:-1]), what="AC")

    def _input_rhs(self, flat: FlatCircuit, source: str | None = None) -> np.ndarray:
        source = source or self.io.input
        system = assemble(flat)
        b = system.excitation(source)
        if not np.any(b):
            b = np.zeros(flat.size, dtype=complex)
            for row, _dc, _ac in system.source_rows[source.lower()]:
                b[row] = 1.0
        return b

    def response(self, node: str, frequencies: np.ndarray | None = None, *, ideal: bool = False,
                 source: str | None = None) -> np.ndarray:
        """Complex V(node)/V(source) over ``frequencies`` (default: the band grid).

        ``source`` defaults to ``[io] input``; a channel's node is excited by its
        own channel's source (:meth:`source_for`).
        """
        frequencies = self.band_grid if frequencies is None else np.atleast_1d(np.asarray(frequencies, float))
        source = source or self.io.input
        # arrays are unhashable: the grid's bytes key the cache (equal grids, equal bytes)
        key = (ideal, frequencies.tobytes(), source.lower())
        cache = self.__dict__.setdefault("_responses", {})
        flat = self.scoped("ideal" if ideal else "real", source)
        if key not in cache:
            cache[key] = self._solve(flat, self._input_rhs(flat, source), frequencies)
        solution = cache[key]
        if node.lower() not in flat.node_index and node not in flat.node_index:
            return np.zeros(solution.shape[0], dtype=complex)  # another channel's node: not excited
        index = flat.node(node)
        return solution[:, index] if index >= 0 else np.zeros(solution.shape[0], dtype=complex)

    def peak_amplitude(self, node: str) -> float:
        """Largest |V(node)| over the band for the expected input amplitude (V)."""
        amplitude = self.spec.input_amplitude_v or 0.0
        return float(amplitude * np.max(np.abs(self.response(node, source=self.source_for(node)))))

    def noise_gain(self, path: str, frequencies: np.ndarray | None = None) -> np.ndarray:
        """Noise gain of op-amp ``path``: V(out) per volt in series with its + input, ideal network."""
        frequencies = self.band_grid if frequencies is None else np.atleast_1d(np.asarray(frequencies, float))
        flat = self.scoped("ideal", path)
        row = flat.branch_index[path.lower()][0]
        rhs = np.zeros(flat.size, dtype=complex)
        rhs[row] = -1.0  # ideal row: V+ - V- = b; a source vn in series with V+ gives b = -vn
        out = flat.node(next(o.out for o in self.opamps if o.path == path))
        return self._solve(flat, rhs, frequencies)[:, out]

    def impedance(self, node: str, frequencies: np.ndarray) -> np.ndarray:
        """Impedance from ``node`` to ground, sources zeroed, every diode open (real op-amps)."""
        flat = self.scoped("open", node)
        index = flat.node(node)
        rhs = np.zeros(flat.size, dtype=complex)
        rhs[index] = 1.0
        frequencies = np.atleast_1d(np.asarray(frequencies, dtype=float))
        dc = frequencies == 0
        result = np.empty(frequencies.shape, dtype=complex)
        if np.any(~dc):
            result[~dc] = self._solve(flat, rhs, frequencies[~dc])[:, index]
        if np.any(dc):
            system = assemble(flat)
            result[dc] = solve_stacked(system.G, rhs, what="DC")[index]
        return result

    # ---------------------------------------------------------------- DC
    @cached_property
    def dc_sweep_values(self) -> np.ndarray | None:
        """Values of the DC-swept ``.param`` for a DC design (``None`` for AC designs)."""
        if self.io.analysis != "dc":
            return None
        fsr = self.design.parts.fsr
        span = self.io.dc_range
        if fsr is not None and fsr.force_param.lower() == (self.io.dc_param or "").lower():
            span = self.spec.force_range_n or span
            if fsr.max_force_n is not None and span is not None:
                span = (span[0], max(span[1], fsr.max_force_n))
        assert span is not None
        low, high = span
        if low > 0 and high / low > 10:
            return np.geomspace(low, high, 41)
        return np.linspace(low, high, 41)

    @cached_property
    def operating_point(self):
        """DC operating point (batched over :attr:`dc_sweep_values` for DC designs)."""
        from circuitlab.analysis.op import operating_point

        values = None
        if self.dc_sweep_values is not None:
            values = {self.io.dc_param: self.dc_sweep_values}
        circuit = self.design.circuit
        if circuit is not self.linear and values is None:
            try:
                return operating_point(circuit)
            except (ImportError, AnalysisError):
                self.notes.append("DC operating point of the circuit without its rectifier diodes")
        return operating_point(self.linear, values=values)

    def dc_voltages(self, node: str) -> np.ndarray:
        """DC voltage of ``node`` at every DC point (1-D)."""
        return np.atleast_1d(np.asarray(self.operating_point.voltage(node), dtype=float))

    # ------------------------------------------------------------ helpers
    def elements_at(self, node: str, *,
                    categories: tuple[str, ...] = (registry.RESISTOR, registry.CAPACITOR)) -> tuple[str, ...]:
        """Paths of the elements of ``categories`` (:data:`circuitlab.netlist.registry.CATEGORIES`)
        connected to ``node``: its resistors and capacitors by default."""
        key = node.lower()
        return tuple(f.path for f in self.flat.elements
                     if registry.is_a(f.element, *categories) and key in (n.lower() for n in f.nodes))

    def value_of(self, flat: FlatElement) -> Any:
        """The evaluated primary value of ``flat`` (R, C, L, gain ...), or ``None`` without one."""
        primary = flat.element.primary_field
        return flat.values.get(primary) if primary else None


def format_hz(value: float) -> str:
    from circuitlab.values import format_engineering

    return format_engineering(value, "Hz", digits=3)


def format_v(value: float) -> str:
    from circuitlab.values import format_engineering

    return format_engineering(value, "V", digits=3)


def db(value: Any) -> Any:
    with np.errstate(divide="ignore"):
        return 20 * np.log10(np.abs(value))


def isfinite(value: float) -> bool:
    return math.isfinite(value)
