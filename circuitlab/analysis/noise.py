"""Noise analysis: every element's noise at an output, as SPICE ``.noise`` computes it.

The circuit is linearized at its DC operating point (as for ``.ac``); each element kind
declares its noise sources (its ``noise`` hook, :mod:`circuitlab.netlist.elements`), and one
solve of the transposed system per frequency gives the transfer of every source to the output
(the adjoint method of SPICE).  The method and each element's sources: docs/noise.md.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from circuitlab.analysis import engines
from circuitlab.analysis.frequencies import frequency_grid
from circuitlab.analysis.linear import output_vector, prepare, solve_stacked, solve_sweep
from circuitlab.analysis.mna import assemble, unit_excitation
from circuitlab.analysis.results_noise import NoiseResult
from circuitlab.analysis.sparse import Pencil, is_sparse
from circuitlab.budgets import require_memory
from circuitlab.errors import AnalysisError, EngineError
from circuitlab.netlist.circuit import Circuit, FlatCircuit
from circuitlab.netlist import registry

__all__ = ["noise_analysis", "NoiseResult"]

#: Bytes of one stacked chunk of transposed matrices (frequencies are solved in chunks).
CHUNK_BYTES = 256 * 2**20


class _Sources:
    """Noise sources as (label, element, kind, injection, psd(f)) rows."""

    def __init__(self, size: int) -> None:
        self.size = size
        self.labels: list[str] = []
        self.elements: list[str] = []
        self.entries: list[tuple[int, int, float]] = []  # (source, row, weight): a few per source
        self.densities: list[Any] = []

    def add(self, label: str, element: str, injection: Mapping[int, float], density: Any) -> None:
        index = len(self.labels)
        for row, weight in injection.items():
            if row >= 0:
                self.entries.append((index, row, weight))
        self.labels.append(label)
        self.elements.append(element)
        self.densities.append(density)

    def injections(self):
        """Sparse ``(sources, n)`` matrix of the injections (each source touches one or two rows)."""
        import scipy.sparse

        sources, rows, weights = (np.array(column) for column in zip(*self.entries)) if self.entries \
            else (np.zeros(0, dtype=int), np.zeros(0, dtype=int), np.zeros(0))
        return scipy.sparse.csr_matrix((weights.astype(float), (sources, rows)),
                                       shape=(len(self.labels), self.size))


def _operating_point(flat: FlatCircuit) -> tuple[dict[str, dict[str, float]] | None, dict[str, Any], list[str]]:
    """Linearization of the nonlinear elements and each device's noise at the operating point.

    Returns the linearization, ``element (lower case) -> (device, folded conductance
    of output 0 or None, noise list)`` where the noise list is the device module's
    ``noise(u, p, c, g)``, and notes.
    """
    if flat.is_linear:
        return None, {}, []
    # _dc_waveforms: the sources' DC values exactly as the AC linearization takes them
    from circuitlab.analysis.nonlinear import DEFAULT_GMIN, _dc_waveforms, build_system, solve_dc, source_values
    from circuitlab.analysis.small_signal import linearize, linearized_names

    linearization = linearize(flat)
    system = build_system(flat, gmin=DEFAULT_GMIN, sparse=None)
    b = system.rhs(source_values(system, waveforms=_dc_waveforms(system)))
    x, _ = solve_dc(system, b, where="operating point for the noise analysis")
    u = system.port_voltages(x)
    currents, g, _, _ = system.evaluate(u)
    device_noise: dict[str, Any] = {}
    for d, device in enumerate(system.devices):
        c0, c1 = system.control_offsets[d], system.control_offsets[d + 1]
        o0, o1 = system.output_offsets[d], system.output_offsets[d + 1]
        entries = device.module.noise(u[c0:c1], system.parameters[d], currents[o0:o1], g[o0:o1, c0:c1])
        device_noise[device.element.lower()] = (device, float(g[o0, c0]) if o1 > o0 and c1 > c0 else None,
                                                entries)
    names = linearized_names(flat, linearization)
    notes = [f"nonlinear element(s) {names} linearized at the DC operating point"] if names else []
    return linearization, device_noise, notes


class _Environment:
    """What an element's :meth:`~circuitlab.netlist.elements.Element.noise` hook reads and adds to."""

    def __init__(self, flat: FlatCircuit, sources: _Sources, linearization: Mapping[str, Mapping[str, float]] | None,
                 device_noise: Mapping[str, Any], kelvin: float, temperature_c: float,
                 internal_nodes: Mapping[str, int]) -> None:
        self.flat = flat
        self.internal_nodes = internal_nodes
        self.sources = sources
        self.linearization = linearization
        self.device_noise = device_noise
        self.kelvin = kelvin
        self.temperature_c = temperature_c
        self.defaults_used: list[str] = []

    def node(self, name: str) -> int:
        return self.flat.node(name)

    def branch(self, path: str) -> int:
        return self.flat.branch_index[path.lower()][0]

    def add(self, label: str, element: str, injection: Mapping[int, float], density: Any) -> None:
        self.sources.add(label, element, injection, density)

    def operating_point(self, path: str) -> Mapping[str, float] | None:
        return (self.linearization or {}).get(path.lower())

    def device_sources(self, item: Any, nodes: tuple[int, ...]) -> None:
        noise = self.device_noise.get(item.path.lower())
        if noise is not None:
            prefix = item.path.lower() + "#"
            internal = {key[len(prefix):]: index for key, index in self.internal_nodes.items()
                        if key.startswith(prefix)}
            _device_sources(item, list(nodes), noise, self.sources, internal)

    def note_default(self, path: str) -> None:
        self.defaults_used.append(path)


def _collect(flat: FlatCircuit, linearization: Mapping[str, Mapping[str, float]] | None,
             device_noise: Mapping[str, Any], kelvin: float, temperature_c: float,
             notes: list[str], size: int, internal_nodes: Mapping[str, int]) -> _Sources:
    sources = _Sources(size)
    environment = _Environment(flat, sources, linearization, device_noise, kelvin, temperature_c,
                               internal_nodes)
    for item in flat.elements:  # each kind declares its noise sources (noiseless by default)
        item.element.noise(item, tuple(flat.node(n) for n in item.nodes), environment)
    if environment.defaults_used:
        from circuitlab.models.opamp_parts import DEFAULT_NOISE

        notes.append(f"op-amp(s) {', '.join(environment.defaults_used)} are not library parts: default input "
                     f"noise en = {DEFAULT_NOISE['en'] * 1e9:g} nV/rtHz, in = {DEFAULT_NOISE['in'] * 1e15:g} fA/rtHz")
    return sources


def _device_sources(item: Any, nodes: list[int], noise: Any, sources: _Sources,
                    internal: Mapping[str, int] | None = None) -> None:
    """A device's noise currents injected where its small-signal stamp has them.

    A device whose linearization keeps its internal nodes (``internal``: terminal ->
    unknown of the node behind its series resistance, as ngspice's bjtnoise.c,
    jfetnoise.c, mos1noise.c and dionoise.c) gets every source between the nodes it names:
    the thermal noise of a series resistance between terminal and internal node, shot
    and flicker noise at the internal nodes.  Otherwise an internal node is merged with
    the external terminal behind its series resistance; for a one-junction device with
    RS folded into the junction, ``g = gd / (1 + RS gd)``, a current across the junction
    is seen across the terminals times ``1 / (1 + RS gd)``, and the thermal current of
    RS times ``RS gd / (1 + RS gd)`` (power densities: the squares).
    """
    device, junction, entries = noise
    module = device.module
    path = item.path
    terminal_node = dict(zip(module.TERMINALS, nodes))
    resistance = {internal: r for terminal, internal, r in module.series_resistances(device.parameters)
                  if r > 0}
    outer = {internal: terminal for terminal, internal, _ in module.series_resistances(device.parameters)}

    internal = internal or {}
    kept = {inner: internal[terminal] for terminal, inner, r in module.series_resistances(device.parameters)
            if r > 0 and terminal in internal}

    def node_of(name: str) -> int:
        if name in kept:
            return kept[name]
        return terminal_node.get(outer.get(name, name), -1)

    folded = len(module.OUTPUTS) == 1 and junction is not None and bool(resistance) and not kept
    rs = sum(resistance.values()) if folded else 0.0
    for where, kind, density in entries:
        if isinstance(where, tuple) and folded:  # RS's thermal current, seen across the junction
            pair = module.OUTPUTS[0]
            scale = (rs * junction / (1.0 + rs * junction)) ** 2
        elif isinstance(where, tuple):
            pair = where
            scale = 1.0
        else:
            source, target = module.OUTPUTS[where]
            pair = (source, target)
            scale = 1.0 / (1.0 + rs * junction) ** 2 if folded else 1.0
        # a noise current from the first terminal of the pair to the second (its sign is immaterial)
        injection: dict[int, float] = {}
        for name, sign in ((pair[0], 1.0), (pair[1], -1.0)):
            node = node_of(name)
            injection[node] = injection.get(node, 0.0) + sign
        if all(abs(weight) == 0 for weight in injection.values()):
            continue
        if callable(density) and scale != 1.0:
            sources.add(f"{path} {kind}", path, injection, lambda f, psd=density, factor=scale: factor * psd(f))
        else:
            sources.add(f"{path} {kind}", path, injection, density)


def noise_analysis(
    circuit: Circuit | FlatCircuit,
    *,
    node: str,
    source: str | None = None,
    reference: str | None = None,
    frequencies: Any = None,
    fstart: float = 1.0,
    fstop: float = 1e6,
    points_per_decade: int = 50,
    values: Mapping[str, Any] | None = None,
    engine: str = "builtin",
    timeout: float | None = None,
) -> NoiseResult:
    """Output and input-referred noise of ``V(node) - V(reference)``, per noise source.

    Parameters
    ----------
    circuit
        A circuit or flattened circuit (numeric, without a batch axis).
    node, reference
        Output node and optional reference node.
    source
        Independent source the noise is referred to (its transfer to the output
        divides the output density); ``None`` gives output noise only.
    frequencies
        Frequencies in Hz; default the ``.ac dec`` grid of ``fstart``, ``fstop``,
        ``points_per_decade`` (:func:`~circuitlab.analysis.ac.frequency_grid`).
    fstart, fstop, points_per_decade
        The grid when ``frequencies`` is not given.
    values
        Element or ``.param`` substitutions (scalars).
    engine
        ``"builtin"`` (default) or ``"ngspice"``
        (:func:`circuitlab.analysis.ngspice.ngspice_noise`: the total noise only),
        which needs ``source`` and refuses ``frequencies`` in one line.
    timeout
        Seconds before an ngspice run is stopped (ngspice only).

    Returns
    -------
    NoiseResult

    Raises
    ------
    circuitlab.errors.AnalysisError
        For a batch (array values), an unknown node or source, a singular system.

    Examples
    --------
    >>> rc = Circuit.from_spice("rc\\nV1 in 0 ac 1\\nR1 in out 1k\\nC1 out 0 1u\\n")
    >>> result = noise_analysis(rc, node="out", source="V1", fstart=1e-3, fstop=1e9)
    >>> round(result.integrated_output() ** 2 * 1e-6 / 1.380649e-23 / 300.15, 4)  # in units of kT/C
    1.0
    """
    if engines.check_engine(engine) == "ngspice":
        from circuitlab.analysis.ngspice import DEFAULT_TIMEOUT, ngspice_noise

        engines.refuse_options("noise_analysis", {"frequencies": frequencies}, why={
            "frequencies": "ngspice sweeps a dec grid; give fstart, fstop, points_per_decade"})
        if source is None:
            raise EngineError("the ngspice engine needs source= of noise_analysis (ngspice refers "
                              "its noise to an input source)")
        return ngspice_noise(engines.ngspice_circuit(circuit, values, "noise_analysis"), node=node,
                             source=source, reference=reference, fstart=fstart, fstop=fstop,
                             points_per_decade=points_per_decade,
                             timeout=DEFAULT_TIMEOUT if timeout is None else timeout)
    engines.refuse_options("noise_analysis", {"timeout": timeout}, engine="builtin",
                           why={"timeout": "only an ngspice run has a timeout"})
    if frequencies is None:
        frequency = frequency_grid(fstart, fstop, points_per_decade)
    else:
        frequency = np.atleast_1d(np.asarray(frequencies, dtype=float))
        if frequency.ndim != 1 or not np.all(np.isfinite(frequency)) or np.any(frequency <= 0) \
                or np.any(np.diff(frequency) <= 0):
            raise AnalysisError("noise frequencies must be finite, positive and increasing")
    flat = prepare(circuit, values=values)
    if any(np.ndim(v) for f in flat.elements for v in f.values.values()):
        raise AnalysisError("noise analysis of a batch: analyse one set of values at a time")
    from circuitlab.analysis.directives import simulation_temperature

    temperature_c, _ = simulation_temperature(flat.circuit)
    kelvin = temperature_c + 273.15
    linearization, device_noise, notes = _operating_point(flat)
    system = assemble(flat, linearization, sparse=None)
    c = system.pad(output_vector(flat, node, reference))
    sources = _collect(flat, linearization, device_noise, kelvin, temperature_c, notes,
                       system.size, system.internal_nodes)
    injections = sources.injections()
    n = system.size
    require_memory(16.0 * frequency.size * (len(sources.labels) + 2) + 8.0 * frequency.size * len(sources.labels),
                   "the noise analysis")
    pencil = Pencil(system.G, system.C) if is_sparse(system.G) else None
    per_chunk = max(1, int(CHUNK_BYTES // (16 * n * (1 if pencil is not None else n))))
    transfer = np.empty((len(sources.labels), frequency.size), dtype=complex)
    gain = None
    excitation = system.pad(unit_excitation(flat, source)) if source is not None else None
    if excitation is not None:
        gain = np.empty(frequency.size, dtype=complex)
    G_T, C_T = system.G.T, system.C.T
    for start in range(0, frequency.size, per_chunk):
        chunk = slice(start, start + per_chunk)
        omega = 2 * np.pi * frequency[chunk]
        # adjoint: y = (G + jwC)^-T c, then v_out = y . b for every injection b
        if pencil is not None:  # the transposed solves of the sparse LU of G + jwC itself
            adjoint = solve_sweep(pencil, 1j * omega, c.astype(complex), what="noise", flat=flat,
                                  frequency=frequency[chunk], trans="T")
        else:
            stack = G_T[None, :, :] + 1j * omega[:, None, None] * C_T[None, :, :]
            adjoint = solve_stacked(stack, np.broadcast_to(c.astype(complex), stack.shape[:-1]),
                                    what="noise", flat=flat, frequency=frequency[chunk])
        transfer[:, chunk] = injections @ adjoint.T
        if excitation is not None:
            gain[chunk] = adjoint @ excitation
    if not np.all(np.isfinite(transfer)):
        raise AnalysisError("the noise transfer is not finite: the linearized system is singular at some "
                            "frequency", source=flat.circuit.source)
    densities = np.array([np.broadcast_to(d(frequency) if callable(d) else d, frequency.shape)
                          for d in sources.densities]).reshape(len(sources.labels), frequency.size)
    contributions = np.abs(transfer) ** 2 * densities
    input_unit = "V"
    if source is not None:
        matches = [f for f in flat.sources if f.path.lower() == source.lower()]
        input_unit = "A" if matches and registry.is_a(matches[0].element, registry.CURRENT_SOURCE) else "V"
        if not np.any(np.abs(gain) > 0):
            raise AnalysisError(f"the source {source} does not reach V({node}): nothing to refer the noise to",
                                source=flat.circuit.source)
    return NoiseResult(frequency=frequency, sources=tuple(sources.labels), elements=tuple(sources.elements),
                       contributions=contributions, gain=gain, node=node, reference=reference, source=source,
                       input_unit=input_unit, temperature_c=temperature_c, notes=tuple(notes))
