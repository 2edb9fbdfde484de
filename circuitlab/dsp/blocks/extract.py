"""Extraction of an analog block from a circuit: :func:`analog_block`.

MNA responses of node selectors, the exact independence test of the diodes
(probe conductances), the ``V(node)/V(input_node)`` ratio in ZPK form with
common roots cancelled, and the self-check against a direct MNA solution.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from circuitlab.dsp.blocks.block import AnalogBlock, _readonly
from circuitlab.dsp.blocks.roots import _symmetrize, cancel_common_roots
from circuitlab.dsp.discretize import analog_frequency_response
from circuitlab.errors import AnalysisError, CircuitlabError, warn_numerical

__all__ = ["analog_block"]


_PROBE_CONDUCTANCES = (1e-9, 1e-1)
_SELF_CHECK_TOLERANCE = 1e-6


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
        return system.pad(unit_excitation(flat, source))  # zero at devices' internal nodes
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
        from circuitlab.analysis.linear import singular_matrix_error

        raise singular_matrix_error(matrices, "AC", flat, frequency=np.asarray(freqs, dtype=float)) from None
    return [solution[..., :flat.size] @ c for c in outputs]  # the circuit's own unknowns


def _diode_paths(flat: Any) -> list[str]:
    return [f.path.lower() for f in flat.of_kinds(lambda kind: not kind.linear)]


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
        If given, the block is ``V(node) / V(input_node)`` (see the
        :mod:`circuitlab.dsp.blocks` documentation: ratio of two transfer
        functions from the same excitation, common roots cancelled).
    input_reference
        Reference of the input voltage ``V(input_node) - V(input_reference)``.
    values
        Element or ``.param`` substitutions (scalars only).
    ideal_opamps
        Replace every op-amp with an ideal one.
    cancel_tolerance
        Relative distance under which a pole and a zero cancel.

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
                                f"V({node})/V({input_node})", source=flat.circuit.source)
        zeros = np.concatenate([zeros, pi])
        poles = np.concatenate([poles, zi])
        gain = gain / ki
    scale = float(np.max(np.abs(np.concatenate([zeros, poles])), initial=1.0))
    zeros, poles, cancelled = cancel_common_roots(zeros, poles, tolerance=cancel_tolerance, scale=scale)
    if cancelled:
        notes.append(f"{cancelled} coinciding pole-zero pair(s) cancelled (modes the output does not see)")
    zeros, poles = _symmetrize(zeros), _symmetrize(poles)
    if gain == 0:
        raise AnalysisError(f"V({node}) is identically zero for this excitation", source=flat.circuit.source)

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
