"""Small-signal linearization of nonlinear elements at the DC operating point.

:func:`linearize` solves the operating point and returns, per nonlinear element, the values
its linear stamp needs, so that :func:`circuitlab.analysis.ac.ac_analysis` treats a nonlinear
circuit as ngspice's ``.ac`` does; :func:`linearize_batch` does it for each sample of a batch.
What each device gives: docs/analysis.md, "Small-signal linearization".
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from circuitlab.netlist.circuit import FlatCircuit

__all__ = ["linearize", "linearize_batch", "linearize_with_system", "batch_shape", "batch_sample",
           "nonlinear_elements", "linearized_names"]


def nonlinear_elements(flat: FlatCircuit) -> tuple[Any, ...]:
    """The elements of ``flat`` that are nonlinear at DC (devices, ``limited`` op-amps), in netlist order.

    Parameters
    ----------
    flat
        A flattened circuit.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> clamp = Circuit.from_spice("clamp\\nV1 in 0 5\\nR1 in a 1k\\nD1 a 0 DX\\n.model DX D(IS=1e-14)\\n")
    >>> [element.path for element in nonlinear_elements(clamp.flatten())]
    ['D1']
    """
    from circuitlab.netlist import registry

    return tuple(
        f for f in flat.of_kinds(lambda kind: not kind.linear or registry.is_opamp(kind))
        if not f.element.linear
        or (registry.is_opamp(f.element) and f.element.level == "limited" and not f.values.get("ideal")))


def linearized_names(flat: FlatCircuit, linearization: dict[str, dict[str, Any]] | None) -> str:
    """The elements whose small-signal values differ from their model, e.g. ``"X1 (saturated), D1"``.

    Every device of ``linearization``, and the limited op-amps whose ``a0`` or ``gbw`` moved
    from the model's in any sample (clipped or slewing: marked ``(saturated)``); empty if none.

    Parameters
    ----------
    flat
        The flattened circuit.
    linearization
        As :func:`linearize` or :func:`linearize_batch` return it.
    """
    # 1e-6 relative separates the two cases: in its linear region an op-amp keeps its model's a0
    # and gbw, clipped its gain collapses (a saturated stage: -67.78 dB, unclipped 39.99 dB)
    names = []
    for element in nonlinear_elements(flat):
        values = (linearization or {}).get(element.path.lower())
        if values is None:
            continue
        if element.element.linear:  # a limited op-amp
            if all(_close(values[key], element.values[key]) for key in ("a0", "gbw")):
                continue
            names.append(f"{element.path} (saturated)")
        else:
            names.append(element.path)
    return ", ".join(names)


def _close(value: Any, model: Any) -> bool:
    """``numpy.allclose(value, model, rtol=1e-6, atol=0)``, without numpy for two finite floats."""
    if type(value) is float and type(model) is float and math.isfinite(value) and math.isfinite(model):
        return abs(value - model) <= 1e-6 * abs(model)
    return bool(np.allclose(value, np.asarray(model, dtype=float), rtol=1e-6, atol=0))


#: value types that never carry a batch axis (told apart without a numpy call)
_SCALARS = (float, int, bool, str, type(None))


def batch_shape(flat: FlatCircuit) -> tuple[int, ...]:
    """Broadcast shape of the array-valued element values of ``flat`` (``()`` for one circuit).

    Parameters
    ----------
    flat
        A flattened numeric circuit.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> divider = Circuit.from_spice("divider\\nV1 in 0 1\\nR1 in out 1k\\nR2 out 0 1k\\n")
    >>> batch_shape(divider.flatten(values={"R1": np.array([1e3, 2e3, 4e3])}))
    (3,)
    """
    shape: tuple[int, ...] = ()
    for flat_element in flat.elements:
        for value in flat_element.values.values():
            if type(value) not in _SCALARS and np.ndim(value):
                shape = np.broadcast_shapes(shape, np.shape(value))
    return shape


def batch_sample(flat: FlatCircuit, index: tuple[int, ...], shape: tuple[int, ...] | None = None) -> FlatCircuit:
    """Sample ``index`` of a batched flat circuit, as a circuit with scalar values.

    Parameters
    ----------
    flat
        A flattened numeric circuit with array-valued element values.
    index
        Index into the batch shape (one integer per batch axis).
    shape
        The batch shape (default :func:`batch_shape` of ``flat``).
    """
    shape = batch_shape(flat) if shape is None else shape

    def pick(value: Any) -> Any:
        if not np.ndim(value):
            return value
        return np.broadcast_to(np.asarray(value), shape)[index].item()

    elements = tuple(
        replace(f, values={key: pick(value) for key, value in f.values.items()})
        if any(np.ndim(value) for value in f.values.values()) else f
        for f in flat.elements)
    return replace(flat, elements=elements)


def linearize(flat: FlatCircuit, **options: Any) -> dict[str, dict[str, float]]:
    """Small-signal values of the nonlinear elements of ``flat`` at its operating point.

    Parameters
    ----------
    flat
        A flattened numeric circuit.
    **options
        Passed to :func:`circuitlab.analysis.nonlinear.solve_operating_point`.

    Returns
    -------
    dict
        ``{path (lower case): {"conductance": g, "capacitance": c}}`` for
        diodes and ``{path: {"a0": ..., "gbw": ...}}`` for limited op-amps.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> clamp = Circuit.from_spice("clamp\\nV1 in 0 5\\nR1 in a 1k\\nD1 a 0 DX\\n.model DX D(IS=1e-14)\\n")
    >>> round(linearize(clamp.flatten())["d1"]["conductance"], 4)  # I_D / V_T = 4.307 mA / 25.86 mV
    0.1665
    """
    return _linearize(flat, **options)[0]


def linearize_with_system(flat: FlatCircuit, **options: Any) -> tuple[dict[str, dict[str, float]], Any]:
    """:func:`linearize`, and the DC system it solved (which knows the circuit's independent components).

    Parameters
    ----------
    flat, **options
        As for :func:`linearize` (one circuit, no batch axis).

    Returns
    -------
    (values, system)
        The small-signal values and the :class:`~circuitlab.analysis.nonlinear.NonlinearSystem`
        (:func:`~circuitlab.analysis.nonlinear.element_components` reads it).

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> clamp = Circuit.from_spice("clamp\\nV1 in 0 5\\nR1 in a 1k\\nD1 a 0 DX\\n.model DX D(IS=1e-14)\\n")
    >>> values, system = linearize_with_system(clamp.flatten())
    >>> sorted(values), system.names
    (['d1'], ('v(in)', 'v(a)', 'i(V1)'))
    """
    values, _, system = _linearize(flat, **options)
    return values, system


def linearize_batch(flat: FlatCircuit, **options: Any) -> dict[str, dict[str, Any]]:
    """Small-signal values of a batched circuit, each sample at its own operating point.

    One Newton solve a sample, warm-started from the previous one (milliseconds for the slip stage).

    Parameters
    ----------
    flat, **options
        A flattened numeric circuit, batched by its array values (:func:`batch_shape`);
        options for :func:`circuitlab.analysis.nonlinear.solve_dc` (``gmin`` for the system).

    Returns
    -------
    dict
        As :func:`linearize`, with every value an array of the batch shape.

    Raises
    ------
    circuitlab.errors.ConvergenceError
        A sample's operating point does not converge (the message gives its index).
    """
    from circuitlab.errors import CircuitlabError

    shape = batch_shape(flat)
    if not shape:
        return linearize(flat, **options)
    stacked: dict[str, dict[str, np.ndarray]] = {}
    start = None
    for index in np.ndindex(*shape):
        sample = batch_sample(flat, index, shape)
        try:
            values, start, _ = _linearize(sample, initial=start, **dict(options))
        except CircuitlabError as error:
            where = ", ".join(str(i) for i in index)
            raise type(error)(f"sample [{where}] of the batch: {error.message}", source=error.source,
                              line=error.line, element=error.element) from None
        for key, fields in values.items():
            target = stacked.setdefault(key, {})
            for name, value in fields.items():
                target.setdefault(name, np.empty(shape))[index] = value
    return stacked


def _linearize(flat: FlatCircuit, *, initial: np.ndarray | None = None,
               **options: Any) -> tuple[dict[str, dict[str, float]], np.ndarray, Any]:
    """:func:`linearize`, the operating-point solution it used (for warm starts) and the system."""
    from circuitlab.analysis.nonlinear import (
        DEFAULT_GMIN,
        _dc_waveforms,
        build_system,
        solve_dc,
        source_values,
    )

    gmin = float(options.pop("gmin", DEFAULT_GMIN))
    system = build_system(flat, gmin=gmin, sparse=None, split=True)
    b = system.rhs(source_values(system, waveforms=_dc_waveforms(system)))
    if initial is not None and np.shape(initial) != (system.size,):
        initial = None
    x, _ = solve_dc(system, b, initial=initial, where="operating point for the AC linearization",
                    **options)
    u = system.port_voltages(x)
    _, g, _, cq = system.evaluate(u)
    result: dict[str, dict[str, float]] = {}
    for d, device in enumerate(system.devices):
        c0, c1 = system.control_offsets[d], system.control_offsets[d + 1]
        o0, o1 = system.output_offsets[d], system.output_offsets[d + 1]
        block_g, block_cq = g[o0:o1, c0:c1], cq[o0:o1, c0:c1]
        hook = getattr(device.module, "small_signal", None)
        if hook is not None:
            result[device.element.lower()] = hook(block_g, block_cq, system.parameters[d])
        else:  # the Jacobian blocks themselves, for the element's own small-signal stamp
            values = {f"g{k}_{j}": float(block_g[k, j]) for k in range(o1 - o0) for j in range(c1 - c0)}
            values.update({f"cq{k}_{j}": float(block_cq[k, j])
                           for k in range(o1 - o0) for j in range(c1 - c0)})
            result[device.element.lower()] = values
    return result, x, system
