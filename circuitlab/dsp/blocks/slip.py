"""Analog blocks of a circuit as ZPK, and the whole slip stage as a simulatable model.

:func:`analog_block` extracts the numeric transfer function of a block of a
netlist -- from a source (or the netlist's AC sources) to a node, or
*between two nodes* -- as an :class:`AnalogBlock` (zeros and poles in rad/s,
real gain), ready for :func:`circuitlab.dsp.discretize.discretize`.

Between two nodes
-----------------
``analog_block(circuit, "out", input_node="n1")`` is the in-circuit transfer
``V(out) / V(n1)``: both node voltages are computed from the same excitation
(the netlist's AC sources, or ``source=``), as ZPK from the MNA pencil, and
divided in ZPK form -- the zeros of ``V(n1)`` become poles and its poles
zeros -- after which common roots are cancelled (a pole and a zero closer than
``cancel_tolerance`` relative to their magnitude; the modes of the network
upstream of ``n1`` appear in both and cancel).  This is what an AC analysis
shows as ``V(out)/V(n1)``; it includes the loading of ``n1`` by the block (a
different thing from driving ``n1`` from an ideal source, which removes that
loading).  The result is checked against a direct MNA solution of the ratio at
a few frequencies (a :class:`~circuitlab.errors.NumericalWarning` if it
disagrees by more than 1e-6).

Nonlinear elements
------------------
A diode has no transfer function; a block that does not *depend* on it still
has one -- e.g. the rectifier input of the slip stage, driven by an op-amp
output: the diode loads a node whose voltage is set by a voltage source.
:func:`analog_block` tests this exactly: the block's response is computed with
every diode replaced by a conductance of 1e-9 S and of 0.1 S (and mixed);
a linear response is a bilinear (Moebius) function of each conductance, so if
it is the same for two different values it does not depend on it at all.
If the block is independent, the diodes' extra (uncontrollable or
unobservable) modes cancel in the ZPK; otherwise the circuit is linearized at
its DC operating point with ``circuitlab.analysis.small_signal.linearize``
when that module is installed, or a one-line
:class:`~circuitlab.errors.AnalysisError` says which element is in the way.

The slip stage
--------------
:func:`slip_stage` turns a slip-stage netlist (default: the brief §3 values,
:data:`THESIS_SLIP_STAGE_NETLIST`) into a :class:`SlipStage`: the linear
block from the input source to the rectifier input (the diode's anode), plus
an :class:`~circuitlab.dsp.envelope.EnvelopeDetector` with the diode model of
the netlist's ``.model`` card and the ``R6 || C6`` found at the cathode.
:meth:`SlipStage.simulate` runs it sample by sample at a high rate: the
block's Tustin equivalent (with an error report over the signal band) feeding
the diode + RC envelope model.  The op-amps' slew-rate and output-swing limits
are not in the linear model; :meth:`SlipStage.simulate` reports when the
filtered signal gets near them.

Examples
--------
>>> import numpy as np
>>> from circuitlab.netlist.circuit import Circuit
>>> ladder = Circuit.from_spice(
...     "two RCs\\nV1 in 0 ac 1\\nR1 in a 1k\\nC1 a 0 1u\\nR2 a out 1k\\nC2 out 0 1u\\n")
>>> block = analog_block(ladder, "out", input_node="a")
>>> len(block.zeros), len(block.poles)
(0, 1)
>>> round(float(-block.poles[0].real), 6)   # V(out)/V(a) = 1 / (1 + s R2 C2)
1000.0
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from circuitlab.dsp.discretize import (
    METHODS,
    DiscreteFilter,
    DiscretizationErrorReport,
    MethodComparison,
    analog_frequency_response,
    analog_group_delay,
    compare_methods,
    discretize,
)
from circuitlab.dsp.envelope import DiodeModel, EnvelopeDetector, EnvelopeResult, EnvelopeState
from circuitlab.errors import AnalysisError, CircuitlabError, SpecificationError, warn_numerical

__all__ = [
    "AnalogBlock",
    "SlipStage",
    "SlipStageResult",
    "THESIS_SLIP_STAGE_NETLIST",
    "analog_block",
    "cancel_common_roots",
    "slip_stage",
]

#: The slip stage of brief §3 (thesis §4.4.2) with the values that reproduce its numbers:
#: fc1 = 1061 Hz, f2 = 670 Hz, zeta = 0.505, G = 1 + R5/R4 = 67.7, TL074 op-amps,
#: 1N4148 half-wave rectifier into R6 || C6 = 100 kOhm || 100 nF (tau = 10 ms).
#: Same circuit as ``designs/slip_stage/slip_stage.cir`` (the package does not need that folder).
THESIS_SLIP_STAGE_NETLIST = """\
Slip stage (brief sec. 3): C1/R1 high-pass, gain 1 + R5/R4, unity-gain Sallen-Key high-pass, 1N4148 + R6||C6
V1 in 0 dc 0 ac 1
C1 in n1 10n
R1 n1 0 15k
X1 n1 fb o1 TL074
R4 fb 0 1.5k
R5 o1 fb 100k
C2 o1 a 10n
C3 a b 10n
R2 a out 12k
R3 b 0 47k
X2 b out out TL074
.model D1N4148 D(Is=2.52n Rs=0.568 N=1.752 Cjo=4p M=0.4 tt=20n)
D1 out env D1N4148
R6 env 0 100k
C6 env 0 100n
.end
"""

_PROBE_CONDUCTANCES = (1e-9, 1e-1)
_SELF_CHECK_TOLERANCE = 1e-6


def _readonly(values: ArrayLike, dtype: Any = complex) -> NDArray[Any]:
    array = np.array(values, dtype=dtype).reshape(-1)
    array.setflags(write=False)
    return array


def _format_hz(value: float) -> str:
    if value >= 1e6:
        return f"{value / 1e6:.4g} MHz"
    if value >= 1e3:
        return f"{value / 1e3:.4g} kHz"
    return f"{value:.4g} Hz"


# ---------------------------------------------------------------------------
# root cancellation
# ---------------------------------------------------------------------------


def cancel_common_roots(
    zeros: ArrayLike, poles: ArrayLike, *, tolerance: float = 1e-6, scale: float | None = None
) -> tuple[NDArray[np.complex128], NDArray[np.complex128], int]:
    """Remove pole-zero pairs that coincide.

    A zero and a pole cancel when ``|z - p| <= tolerance * max(|z|, |p|, floor)``
    with ``floor = tolerance * scale`` (``scale`` defaults to the largest root
    magnitude; roots at ``s = 0`` cancel each other exactly).  Pairs are
    matched greedily, closest first, and complex roots are handled with their
    conjugates (the result stays conjugate-symmetric).

    Parameters
    ----------
    zeros, poles
        Roots (any units).
    tolerance
        Relative distance under which a pair cancels.
    scale
        Magnitude of the largest relevant root (for roots near the origin).

    Returns
    -------
    zeros, poles, n_cancelled
        The remaining roots and the number of cancelled pairs.
    """
    z = list(np.asarray(zeros, dtype=complex).reshape(-1))
    p = list(np.asarray(poles, dtype=complex).reshape(-1))
    everything = np.abs(np.array(z + p, dtype=complex))
    if scale is None:
        scale = float(np.max(everything, initial=0.0))
    floor = tolerance * max(float(scale), 1e-300)
    cancelled = 0
    while z and p:
        zz = np.array(z)
        pp = np.array(p)
        distance = np.abs(zz[:, None] - pp[None, :])
        size = np.maximum(np.maximum(np.abs(zz)[:, None], np.abs(pp)[None, :]), floor / tolerance)
        relative = distance / size
        i, j = np.unravel_index(int(np.argmin(relative)), relative.shape)
        if relative[i, j] > tolerance and distance[i, j] > floor:
            break
        z.pop(int(i))
        p.pop(int(j))
        cancelled += 1
    return np.array(z, dtype=complex), np.array(p, dtype=complex), cancelled


def _symmetrize(roots: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """Make a nearly conjugate-symmetric root set exactly so (real roots exactly real)."""
    roots = np.array(roots, dtype=complex)
    if roots.size == 0:
        return roots
    magnitude = np.maximum(np.abs(roots), 1e-300)
    real = np.abs(roots.imag) <= 1e-9 * magnitude
    out = list(roots[real].real.astype(complex))
    upper = list(roots[~real & (roots.imag > 0)])
    lower = list(roots[~real & (roots.imag < 0)])
    for root in upper:
        if lower:
            k = int(np.argmin([abs(root - np.conj(other)) for other in lower]))
            mate = lower.pop(k)
            mean = (root + np.conj(mate)) / 2
            out.extend([mean, np.conj(mean)])
        else:  # pragma: no cover - an unpaired complex root means a non-real system
            out.append(complex(root.real))
    out.extend(complex(r.real) for r in lower)
    result = np.array(out, dtype=complex)
    return result[np.lexsort((result.imag, np.abs(result)))]


# ---------------------------------------------------------------------------
# the block
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class AnalogBlock:
    """Analog transfer function of a block of a circuit, in ZPK form.

    ``H(s) = gain * prod(s - zeros) / prod(s - poles)`` with roots in rad/s.

    Attributes
    ----------
    zeros, poles
        Read-only complex arrays (rad/s).
    gain
        Real gain.
    node, reference
        Output ``V(node) - V(reference)``.
    input_node
        Denominator node of a "between two nodes" block (``None``: the
        transfer is from the excitation itself).
    source
        Independent source that excites the block (``None``: the netlist's AC sources).
    title
        Title of the netlist it came from.
    notes
        How it was obtained (cancelled pairs, linearization, independence of diodes).
    """

    zeros: NDArray[np.complex128]
    poles: NDArray[np.complex128]
    gain: float
    node: str = "out"
    reference: str | None = None
    input_node: str | None = None
    source: str | None = None
    title: str = ""
    notes: tuple[str, ...] = ()

    @classmethod
    def from_zpk(cls, zeros: ArrayLike, poles: ArrayLike, gain: float, **labels: Any) -> AnalogBlock:
        """A block from a given analog ZPK (rad/s); ``labels`` fill the other fields."""
        return cls(zeros=_readonly(zeros), poles=_readonly(poles), gain=float(gain), **labels)

    @property
    def zpk(self) -> tuple[NDArray[np.complex128], NDArray[np.complex128], float]:
        """``(zeros, poles, gain)``."""
        return self.zeros, self.poles, self.gain

    @property
    def label(self) -> str:
        """``V(node)/V(input_node)``, ``V(node)/V1`` or ``V(node)``."""
        out = f"V({self.node}{', ' + self.reference if self.reference else ''})"
        if self.input_node is not None:
            return f"{out}/V({self.input_node})"
        if self.source is not None:
            return f"{out}/{self.source}"
        return out

    def corners_hz(self) -> tuple[float, ...]:
        """Distinct corner frequencies ``|root| / 2 pi`` of the non-zero poles and zeros (Hz), ascending."""
        roots = np.concatenate([self.poles, self.zeros])
        values = sorted({round(float(abs(r)) / (2 * math.pi), 9) for r in roots if abs(r) > 0})
        return tuple(values)

    def pole_sections(self) -> tuple[dict[str, float], ...]:
        """Poles as sections: ``{"f_hz", "zeta"}`` per real pole or complex pair (ascending)."""
        sections = []
        for pole in self.poles:
            if pole.imag < 0:
                continue
            magnitude = abs(pole)
            if magnitude == 0:
                sections.append({"f_hz": 0.0, "zeta": math.nan})
                continue
            sections.append({"f_hz": magnitude / (2 * math.pi), "zeta": float(-pole.real / magnitude)})
        return tuple(sorted(sections, key=lambda s: s["f_hz"]))

    def frequency_response(self, freqs: ArrayLike) -> NDArray[np.complex128]:
        """Complex response at ``freqs`` (Hz, any shape)."""
        return analog_frequency_response(self.zeros, self.poles, self.gain, freqs)

    def group_delay(self, freqs: ArrayLike) -> NDArray[np.float64]:
        """Group delay in seconds at ``freqs`` (Hz)."""
        return analog_group_delay(self.zeros, self.poles, freqs)

    def passband_gain(self) -> float:
        """Largest ``|H|`` on a fine log grid spanning the corners."""
        grid = self._grid()
        return float(np.max(np.abs(self.frequency_response(grid))))

    def minus_3db_frequencies(self, *, level_db: float = -3.0) -> tuple[float, ...]:
        """Frequencies (Hz) where ``|H|`` crosses ``level_db`` below :meth:`passband_gain`."""
        from scipy.optimize import brentq

        grid = self._grid()
        peak = self.passband_gain()
        target = peak * 10 ** (level_db / 20)
        values = np.abs(self.frequency_response(grid)) - target
        crossings = []
        for i in np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0):
            crossings.append(float(brentq(
                lambda f: float(abs(self.frequency_response(np.array([f]))[0]) - target),
                grid[i], grid[i + 1], xtol=1e-9 * grid[i])))
        return tuple(crossings)

    def _grid(self) -> NDArray[np.float64]:
        corners = self.corners_hz() or (1.0,)
        return np.geomspace(min(corners) * 1e-3, max(corners) * 1e3, 4000)

    def discretize(
        self,
        fs: float,
        *,
        method: str,
        prewarp: float | None = None,
        gain_frequency: float | None = None,
        matched_delay: bool | None = None,
        discontinuity_correction: bool | None = None,
        check: bool = True,
    ) -> DiscreteFilter:
        """Discrete-time equivalent at ``fs`` (see :func:`circuitlab.dsp.discretize.discretize`)."""
        return discretize(
            self.zeros, self.poles, self.gain, fs, method=method, prewarp=prewarp,  # type: ignore[arg-type]
            gain_frequency=gain_frequency, matched_delay=matched_delay,
            discontinuity_correction=discontinuity_correction, check=check,
        )

    def compare_methods(
        self,
        fs: float,
        *,
        band: tuple[float, float] | None = None,
        methods: Sequence[str] = METHODS,
        prewarp: float | None = None,
        n: int = 400,
        check: bool = True,
    ) -> MethodComparison:
        """All methods at ``fs`` with error reports over ``band`` (default 1 Hz .. 0.45 fs)."""
        band = (1.0, 0.45 * float(fs)) if band is None else band
        return compare_methods(self.zeros, self.poles, self.gain, fs, band=band, methods=methods,
                               prewarp=prewarp, n=n, check=check)

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form: ``zeros``/``poles`` as ``[re, im]`` lists (rad/s), ``gain``, labels, corners."""
        return {
            "zeros": [[float(r.real), float(r.imag)] for r in self.zeros],
            "poles": [[float(r.real), float(r.imag)] for r in self.poles],
            "gain": float(self.gain),
            "node": self.node,
            "reference": self.reference,
            "input_node": self.input_node,
            "source": self.source,
            "corners_hz": list(self.corners_hz()),
            "notes": list(self.notes),
        }

    def summary(self) -> str:
        """Multi-line description: label, roots, corners."""
        lines = [f"analog block {self.label}" + (f" of '{self.title}'" if self.title else "")
                 + f": {self.zeros.size} zeros, {self.poles.size} poles, gain {self.gain:.9g}"]
        lines.append("  zeros (rad/s): " + (", ".join(f"{r:.6g}" for r in self.zeros) or "none"))
        lines.append("  poles (rad/s): " + (", ".join(f"{r:.6g}" for r in self.poles) or "none"))
        parts = []
        for section in self.pole_sections():
            if section["f_hz"] == 0:
                parts.append("0 Hz (integrator)")
            elif section["zeta"] < 1 - 1e-9:
                parts.append(f"{_format_hz(section['f_hz'])} (pair, zeta {section['zeta']:.3g})")
            else:
                parts.append(_format_hz(section["f_hz"]))
        lines.append("  pole corners: " + (", ".join(parts) or "none"))
        lines.extend(f"  note: {note}" for note in self.notes)
        return "\n".join(lines)

    def to_csv(self, path: str | Path, *, freqs: ArrayLike | None = None) -> Path:
        """Write ``freq_hz,mag_db,phase_deg`` of the analog response (atomically)."""
        from circuitlab.io.files import atomic_write_text

        f = self._grid()[::10] if freqs is None else np.asarray(freqs, dtype=float)
        response = self.frequency_response(f)
        with np.errstate(divide="ignore"):
            mag = 20 * np.log10(np.abs(response))
        phase = np.degrees(np.unwrap(np.angle(response)))
        rows = ["freq_hz,mag_db,phase_deg"] + [f"{a!r},{b!r},{c!r}" for a, b, c in zip(f, mag, phase)]
        return atomic_write_text(path, "\n".join(rows) + "\n")

    def plot(self, ax: Any = None, *, freqs: ArrayLike | None = None) -> Any:
        """Magnitude (dB) of the analog response; returns the axes."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        f = self._grid()[::4] if freqs is None else np.asarray(freqs, dtype=float)
        with np.errstate(divide="ignore"):
            ax.semilogx(f, 20 * np.log10(np.abs(self.frequency_response(f))), label=self.label)
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("magnitude (dB)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        return ax


# ---------------------------------------------------------------------------
# extraction from a circuit
# ---------------------------------------------------------------------------


def _as_circuit(circuit: Any) -> Any:
    from circuitlab.netlist.circuit import Circuit, FlatCircuit

    if isinstance(circuit, (Circuit, FlatCircuit)):
        return circuit
    if isinstance(circuit, (str, Path)):
        return Circuit.from_spice(circuit if isinstance(circuit, str) else str(circuit))
    raise CircuitlabError(f"expected a Circuit, a netlist path or netlist text, got {type(circuit).__name__}")


def _excitation(flat: Any, system: Any, source: str | None) -> NDArray[np.complex128]:
    from circuitlab.analysis.mna import unit_excitation

    if source is not None:
        return unit_excitation(flat, source)
    b = np.asarray(system.b_ac, dtype=complex)
    if not np.any(b):
        raise AnalysisError("the circuit has no AC source: give a source 'ac 1' or name one with source=",
                            source=flat.circuit.source)
    return b


def _node_responses(
    flat: Any, outputs: Sequence[NDArray[np.float64]], freqs: NDArray[np.float64],
    overrides: Mapping[str, Mapping[str, Any]] | None, source: str | None,
) -> list[NDArray[np.complex128]]:
    """MNA responses ``c @ x`` of several selectors at ``freqs`` (Hz)."""
    from circuitlab.analysis.mna import assemble

    system = assemble(flat, overrides)
    b = _excitation(flat, system, source)
    omega = 2 * np.pi * np.asarray(freqs, dtype=float)
    matrices = system.G[None, :, :] + 1j * omega[:, None, None] * system.C[None, :, :]
    try:
        solution = np.linalg.solve(matrices, np.broadcast_to(b, (omega.size, b.size))[..., None])[..., 0]
    except np.linalg.LinAlgError:
        raise AnalysisError("the AC matrix is singular: check for floating nodes or loops of sources") from None
    return [solution @ c for c in outputs]


def _diode_paths(flat: Any) -> list[str]:
    return [f.path.lower() for f in flat.elements if not f.element.linear]


def _probe_overrides(paths: Sequence[str], conductances: Sequence[float]) -> dict[str, dict[str, float]]:
    return {path: {"conductance": float(g), "capacitance": 0.0} for path, g in zip(paths, conductances)}


def _linearization(
    flat: Any, outputs: Sequence[NDArray[np.float64]], source: str | None, probe_freqs: NDArray[np.float64]
) -> tuple[dict[str, dict[str, Any]] | None, list[str]]:
    """Values for the nonlinear elements, and notes on how they were chosen."""
    paths = _diode_paths(flat)
    if not paths:
        return None, []
    low, high = _PROBE_CONDUCTANCES
    settings = [[low] * len(paths), [high] * len(paths),
                [low if i % 2 else high for i in range(len(paths))]]
    responses = [_node_responses(flat, outputs, probe_freqs, _probe_overrides(paths, g), source)
                 for g in settings]
    independent = True
    for other in responses[1:]:
        for first, second in zip(responses[0], other):
            scale = np.maximum(np.abs(first), np.max(np.abs(first)) * 1e-12 + 1e-300)
            if np.max(np.abs(first - second) / scale) > 1e-9:
                independent = False
    names = ", ".join(f.path for f in flat.elements if f.path.lower() in paths)
    if independent:
        return _probe_overrides(paths, settings[0]), [
            f"independent of the nonlinear element(s) {names} (the response is the same for a "
            "small-signal conductance of 1e-9 S and 0.1 S), so it is the circuit's exact linear block"
        ]
    try:
        from circuitlab.analysis.small_signal import linearize
    except ImportError:
        raise AnalysisError(
            f"the block depends on the nonlinear element(s) {names}: it has a transfer function "
            "only linearized at an operating point, and circuitlab.analysis.small_signal is not "
            "available; choose a node upstream of them (e.g. the rectifier input)"
        ) from None
    return linearize(flat), [f"nonlinear element(s) {names} linearized at the DC operating point"]


def _probe_frequencies(poles: NDArray[np.complex128], zeros: NDArray[np.complex128]) -> NDArray[np.float64]:
    magnitudes = np.abs(np.concatenate([poles, zeros]))
    magnitudes = magnitudes[magnitudes > 0] / (2 * np.pi)
    if magnitudes.size == 0:
        return np.geomspace(1.0, 1e6, 13)
    return np.geomspace(float(magnitudes.min()) / 30, float(magnitudes.max()) * 30, 17)


def analog_block(
    circuit: Any,
    node: str,
    reference: str | None = None,
    source: str | None = None,
    input_node: str | None = None,
    *,
    input_reference: str | None = None,
    values: Mapping[str, Any] | None = None,
    ideal_opamps: bool = False,
    cancel_tolerance: float = 1e-6,
) -> AnalogBlock:
    """The analog ZPK of a block of a circuit.

    Parameters
    ----------
    circuit
        A :class:`~circuitlab.netlist.circuit.Circuit`, a flattened circuit,
        a netlist path or netlist text.
    node, reference
        Output ``V(node) - V(reference)`` (reference: ground).
    source
        Independent source exciting the block with a unit AC value (default:
        the AC values of the netlist's sources).
    input_node
        If given, the block is ``V(node) / V(input_node)`` (see the module
        documentation: ratio of two transfer functions from the same
        excitation, common roots cancelled).
    input_reference
        Reference of the input voltage ``V(input_node) - V(input_reference)``.
    values
        Element or ``.param`` substitutions (scalars only).
    ideal_opamps
        Replace every op-amp with an ideal one.
    cancel_tolerance
        Relative distance under which a pole and a zero cancel.

    Returns
    -------
    AnalogBlock

    Raises
    ------
    circuitlab.errors.CircuitlabError
        Unknown node or source, no excitation, an input node whose voltage is
        identically zero, or a block that depends on a diode when no
        linearization is available.
    """
    from circuitlab.analysis.linear import output_vector, prepare, transfer_function_zpk

    circuit = _as_circuit(circuit)
    flat = prepare(circuit, values=values, ideal_opamps=ideal_opamps)
    title = getattr(flat.circuit, "title", "") or ""
    c_out = output_vector(flat, node, reference)
    outputs = [c_out]
    if input_node is not None:
        outputs.append(output_vector(flat, input_node, input_reference))
    notes: list[str] = []
    overrides, linear_notes = None, []
    if not flat.is_linear:
        probe = np.geomspace(1.0, 1e7, 15)
        overrides, linear_notes = _linearization(flat, outputs, source, probe)
    notes.extend(linear_notes)

    zeros, poles, gain = transfer_function_zpk(flat, node, reference=reference, source=source, values=overrides)
    if input_node is not None:
        zi, pi, ki = transfer_function_zpk(flat, input_node, reference=input_reference, source=source,
                                           values=overrides)
        if ki == 0 or not math.isfinite(ki):
            raise AnalysisError(f"V({input_node}) is identically zero for this excitation: no transfer "
                                f"V({node})/V({input_node})")
        zeros = np.concatenate([zeros, pi])
        poles = np.concatenate([poles, zi])
        gain = gain / ki
    scale = float(np.max(np.abs(np.concatenate([zeros, poles])), initial=1.0))
    zeros, poles, cancelled = cancel_common_roots(zeros, poles, tolerance=cancel_tolerance, scale=scale)
    if cancelled:
        notes.append(f"{cancelled} coinciding pole-zero pair(s) cancelled (modes the output does not see)")
    zeros, poles = _symmetrize(zeros), _symmetrize(poles)
    if gain == 0:
        raise AnalysisError(f"{'V(' + node + ')'} is identically zero for this excitation")

    # self-check against a direct MNA solution
    freqs = _probe_frequencies(poles, zeros)
    direct = _node_responses(flat, outputs, freqs, overrides, source)
    expected = direct[0] / direct[1] if input_node is not None else direct[0]
    got = analog_frequency_response(zeros, poles, gain, freqs)
    scale_response = np.maximum(np.abs(expected), np.max(np.abs(expected)) * 1e-9)
    mismatch = float(np.max(np.abs(got - expected) / scale_response))
    if not mismatch <= _SELF_CHECK_TOLERANCE:
        warn_numerical(
            f"the ZPK of {node} differs from the direct MNA solution by {mismatch:.1e} (relative) "
            "because the pole/zero extraction or cancellation is ill-conditioned; check the result"
        )
    return AnalogBlock(
        zeros=_readonly(zeros), poles=_readonly(poles), gain=float(gain), node=node, reference=reference,
        input_node=input_node, source=source, title=title, notes=tuple(notes),
    )


# ---------------------------------------------------------------------------
# the slip stage
# ---------------------------------------------------------------------------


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

    def to_csv(self, path: str | Path) -> Path:
        """Write ``time_s,filtered_ch1,...,envelope_ch1,...`` (atomically)."""
        import io

        from circuitlab.io.files import atomic_write_text

        n = self.filtered.shape[0]
        header = ",".join(["time_s"] + [f"filtered_ch{i + 1}" for i in range(n)]
                          + [f"envelope_ch{i + 1}" for i in range(n)])
        buffer = io.StringIO()
        np.savetxt(buffer, np.column_stack([self.envelope.time, self.filtered.T, self.envelope.output.T]),
                   delimiter=",", fmt="%.10g", header=header, comments="")
        return atomic_write_text(path, buffer.getvalue())

    def plot(self, ax: Any = None, *, channel: int = 0) -> Any:
        """Rectifier input and envelope of one channel; returns the axes."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        t = self.envelope.time
        ax.plot(t, self.filtered[channel], lw=0.4, alpha=0.6, label="rectifier input")
        ax.plot(t, self.envelope.output[channel], lw=1.2, label="envelope")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("V")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right")
        return ax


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

        Returns
        -------
        SlipStageResult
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
        from circuitlab.netlist.elements import VoltageSource

        if self.circuit is None:
            raise SpecificationError("engine='tran' needs the stage's circuit (build it with slip_stage)")
        source = self.source
        if source is None:
            sources = [f.path for f in self.circuit.elements if isinstance(f.element, VoltageSource)]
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
    model_name = element.element.model
    area = float(element.values.get("area", 1.0) or 1.0)
    try:
        from circuitlab.analysis.nonlinear import circuit_env
        from circuitlab.models.diodes import diode_model

        model = diode_model(flat.circuit, model_name, element=element.path, env=circuit_env(flat.circuit))
        return DiodeModel(saturation_current=model.saturation_current * area,
                          emission_coefficient=model.emission_coefficient,
                          series_resistance=model.series_resistance / area)
    except ImportError:  # pragma: no cover - the diode library is part of circuitlab
        card = flat.circuit.model(model_name)
        if card is None:
            raise SpecificationError(f"diode model {model_name!r} is not defined", element=element.path) from None
        params = card.parameter_values()
        return DiodeModel(saturation_current=params.get("IS", 1e-14) * area,
                          emission_coefficient=params.get("N", 1.0),
                          series_resistance=params.get("RS", 0.0) / area)


def _envelope_load(flat: Any, node: str, diode_path: str) -> tuple[float, float]:
    """``R`` and ``C`` from ``node`` to ground (parallel combination), refusing anything else."""
    from circuitlab.netlist.elements import Capacitor, Resistor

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
        if not (isinstance(kind, (Resistor, Capacitor)) and len(others) == 1 and others[0] == -1):
            raise SpecificationError(
                f"envelope node {node} has {element.path} besides R || C to ground; the sample-by-sample "
                "model covers a diode into a parallel R || C only", element=element.path)
        value = float(element.values["value"])
        if isinstance(kind, Resistor):
            resistances.append(value)
        else:
            capacitance += value
    if not resistances or capacitance <= 0:
        raise SpecificationError(f"envelope node {node} needs both a resistor and a capacitor to ground")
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

    Returns
    -------
    SlipStage

    Raises
    ------
    circuitlab.errors.CircuitlabError
        For more than one diode, a rectifier input that depends on the diode
        (the model needs it driven by an op-amp output), or an envelope node
        with anything but R || C.
    """
    from circuitlab.analysis.linear import prepare
    from circuitlab.netlist.elements import Diode, OpAmp

    text_default = circuit is None
    circuit = _as_circuit(THESIS_SLIP_STAGE_NETLIST if text_default else circuit)
    flat = prepare(circuit, values=values, ideal_opamps=ideal_opamps)
    diodes = [f for f in flat.elements if isinstance(f.element, Diode)]
    if len(diodes) > 1:
        raise SpecificationError(
            f"the slip-stage model has one half-wave rectifier diode; found {len(diodes)} "
            f"({', '.join(d.path for d in diodes)})")
    if diodes:
        diode = diodes[0]
        anode, cathode = diode.nodes
        if rectifier_input is not None and flat.node(rectifier_input) != flat.node(anode):
            raise SpecificationError(f"rectifier_input {rectifier_input} is not the anode {anode} of {diode.path}")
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
            "it driven by a low-impedance (op-amp) output")
    limits: dict[str, float] = {}
    for element in flat.elements:
        if isinstance(element.element, OpAmp) and element.element.level == "limited":
            v = element.values
            limits["vomax"] = min(limits.get("vomax", math.inf), float(v.get("vomax", math.inf)))
            limits["vomin"] = max(limits.get("vomin", -math.inf), float(v.get("vomin", -math.inf)))
            limits["slew_rate"] = min(limits.get("slew_rate", math.inf), float(v.get("sr", math.inf)))
    description = "brief sec. 3 values (THESIS_SLIP_STAGE_NETLIST)" if text_default else (
        getattr(flat.circuit, "title", "") or "netlist")
    return SlipStage(block=block, detector=detector, rectifier_input=node, envelope_node=envelope_node,
                     opamp_limits=limits, description=description, circuit=flat, source=source)
