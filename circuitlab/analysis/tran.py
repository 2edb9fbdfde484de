"""Transient analysis: companion models, trapezoidal / BDF2 integration, adaptive step.

:func:`transient` integrates ``G x + C dx/dt = b(t) + N c(u)`` (see
:mod:`circuitlab.analysis.nonlinear`) from the DC operating point (or from
``.ic`` / ``uic`` initial conditions).  The time loop runs in a compiled
kernel (:mod:`circuitlab.analysis.tran_kernel`): the linear part is solved
with cached LU factors, the nonlinear devices by a Newton iteration on their
port voltages only.

Step control as in SPICE: the step never exceeds ``max_step`` (by default the
output ``step``, as ngspice's ``tran tstep tstop``), ends exactly on source
breakpoints (PULSE/PWL corners, the SIN delay), restarts at first order after
them, and is chosen from a local-truncation-error estimate
(``reltol``, ``vntol``, ``abstol``, ``trtol``).

Examples
--------
>>> from circuitlab.netlist.circuit import Circuit
>>> rc = Circuit.from_spice("rc\\nV1 in 0 PULSE(0 1 0 1n)\\nR1 in out 1k\\nC1 out 0 1u\\n")
>>> result = transient(rc, stop=5e-3, step=10e-6)
>>> round(float(result.at(1e-3)["v(out)"]), 3)   # 1 - exp(-1)
0.632
"""

from __future__ import annotations

import contextlib
import math
import sys
import time as _time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from circuitlab.analysis import engines
from circuitlab.analysis.results_time import TransientResult, signal_key
from circuitlab.budgets import require_memory
from circuitlab.errors import AnalysisError, CircuitlabError, ConvergenceError, NetlistError
from circuitlab.netlist import registry

__all__ = ["TransientResult", "transient", "parse_tran_directive", "parse_initial_conditions",
           "output_bytes", "METHODS"]

#: integration methods by name
METHODS = {"trapezoidal": 0, "trap": 0, "bdf2": 1, "gear": 1, "gear2": 1}
#: most time steps one transient may take (memory: every accepted point is kept)
MAX_STEPS = 2e7

_CACHE_SLOTS = 12
_JUNCTION_REFERENCE_CONDUCTANCE = 1e-4  # S, see _integrate


def output_bytes(stop: float, max_step: float, signals: int) -> float:
    """Bytes the transient keeps for its output: times and ``signals`` columns of every point.

    The kernel writes every accepted point into a buffer sized for ``stop /
    max_step`` points (plus 2 % and 1024), and the result is a trimmed copy of
    it, so the estimate counts the buffer twice.

    Parameters
    ----------
    stop
        Stop time (s).
    max_step
        Largest internal step (s).
    signals
        Saved node voltages and branch currents.

    Returns
    -------
    float
        The estimate in bytes.

    Examples
    --------
    >>> output_bytes(1.0, 1e-6, 3) / 2**20  # 1e6 points x 4 columns x 8 bytes, twice  # doctest: +ELLIPSIS
    62.3...
    """
    capacity = float(stop) / float(max_step) * 1.02 + 1024
    return 2.0 * capacity * (signals + 1) * 8.0


def _typed(directives: Sequence[Any]) -> list[Any]:
    """Typed dot-cards (:mod:`circuitlab.netlist.directives`); card text is read once here."""
    from circuitlab.netlist.directives import Directive, parse_directive

    return [card if isinstance(card, Directive) else parse_directive(card)
            for card in directives if isinstance(card, Directive) or card.strip()]


def parse_tran_directive(directives: Sequence[Any], env: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """``.tran tstep tstop [tstart [tmax]] [uic]`` of a netlist as ``{"step", "stop", ...}``.

    Parameters
    ----------
    directives
        The typed dot-cards of a netlist
        (:func:`~circuitlab.netlist.directives.directive_cards`), or card
        texts; cards other than ``.tran`` are skipped, and only the first
        ``.tran`` is read.
    env
        Global ``.param`` values, for fields written as ``{expression}``
        (``.tran {tstep} {tstop}``, as ngspice reads them).

    Returns
    -------
    dict
        ``step`` (output step, s), ``stop`` (s) and ``uic`` (bool), plus
        ``start`` (s) and ``max_step`` (s) when given: keyword arguments of
        :func:`transient`.  Empty when there is no ``.tran`` card.

    Raises
    ------
    NetlistError
        When the card has fewer than two numbers.
    ValueParseError
        For a field that is not a SPICE number, or an expression that cannot be
        evaluated (located at the card: ``file:line: .tran: ...``).

    Examples
    --------
    >>> parse_tran_directive([".options reltol=1e-4", ".tran 10u 5m 0 1u uic"])
    {'step': 1e-05, 'stop': 0.005, 'uic': True, 'start': 0.0, 'max_step': 1e-06}
    >>> parse_tran_directive([".op"])
    {}
    """
    from circuitlab.netlist.directives import Tran

    for card in _typed(directives):
        if isinstance(card, Tran):
            try:
                return card.values(env)
            except CircuitlabError as error:
                raise error.located(**card.where()) from None
    return {}


def tran_times(circuit: Any, *, stop: float | None = None, step: float | None = None,
               env: Mapping[str, Any] | None = None) -> tuple[float | None, float | None]:
    """The stop time and output step of a transient: those given, else the first ``.tran`` card's.

    Parameters
    ----------
    circuit
        The circuit whose ``.tran`` card supplies what is not given.
    stop, step
        Seconds, or None to take the card's value (None when there is no card).
    env
        ``.param`` values for the card's expressions (default: the circuit's).

    Returns
    -------
    (float or None, float or None)
        ``stop`` and ``step`` (None: neither given nor on a card), checked
        positive when both are known.

    Raises
    ------
    AnalysisError
        A value that is not positive; one taken from the card is located there
        (``file:line: .tran: the stop time must be positive (got -0.001 s)``).

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> tran_times(Circuit.from_spice("t\\nR1 a 0 1k\\n.tran 10u 5m\\n"), step=1e-6)
    (0.005, 1e-06)
    """
    from circuitlab.netlist.directives import Tran, find_cards

    cards = find_cards(circuit, Tran)
    values: dict[str, Any] = {}
    if cards:  # read even when both are given: a malformed card is refused either way
        from circuitlab.analysis.nonlinear import circuit_env

        values = parse_tran_directive(cards, circuit_env(circuit) if env is None else env)
    where = cards[0].where() if cards else {}
    found = {"stop": values.get("stop") if stop is None else stop,
             "step": values.get("step") if step is None else step}
    if None not in found.values():
        for what, given, key in (("stop time", stop, "stop"), ("output step", step, "step")):
            if not found[key] > 0:
                raise AnalysisError(f"the {what} must be positive (got {found[key]:g} s)",
                                    **(where if given is None else {}))
    return found["stop"], found["step"]


def parse_initial_conditions(directives: Sequence[Any], env: Mapping[str, Any] | None = None,
                             *, keyword: str = ".ic") -> dict[str, float]:
    """Node voltages of the ``.ic v(node)=value ...`` cards (node names as written).

    Parameters
    ----------
    directives
        The typed dot-cards of a netlist (or card texts); every ``.ic`` card is
        read, a later value of a node replacing an earlier one.
    env
        ``.param`` values (:func:`~circuitlab.analysis.nonlinear.circuit_env`)
        for values written as expressions ``{...}``.
    keyword
        ``".ic"``, or ``".nodeset"`` for the operating-point guesses.

    Returns
    -------
    dict of str to float
        Node name (as written in the card) -> initial voltage (V).

    Raises
    ------
    NetlistError
        For an ``.ic`` card that is not a list of ``v(node)=value``.
    ValueParseError
        For an expression that cannot be evaluated (e.g. an unknown
        ``.param``).

    Examples
    --------
    >>> parse_initial_conditions([".ic v(out)=1.5 V(In)={vdd/2}"], {"vdd": 5.0})
    {'out': 1.5, 'In': 2.5}
    """
    from circuitlab.netlist.directives import InitialVoltages

    result: dict[str, float] = {}
    for card in _typed(directives):
        if isinstance(card, InitialVoltages) and card.keyword == keyword:
            try:
                result.update(card.evaluate(env))
            except CircuitlabError as error:
                raise error.located(**card.where()) from None
    return result


def _parse_options(directives: Sequence[Any]) -> dict[str, Any]:
    """The transient-relevant keys of ``.options`` cards (method, tolerances, gmin)."""
    from circuitlab.netlist.directives import Options
    from circuitlab.values import try_parse_value

    result: dict[str, Any] = {}
    for card in _typed(directives):
        if not isinstance(card, Options):
            continue
        for key, value in card.settings:
            value = value or ""
            if key == "method" and value.lower() in METHODS:
                result["method"] = value.lower()
            elif key in ("reltol", "abstol", "vntol", "trtol", "gmin"):
                number = try_parse_value(value)
                if number is not None:
                    result[key] = number
    return result


def _nodeset_guess(system: Any, b0: np.ndarray, hold: Mapping[int, float]) -> np.ndarray | None:
    """The initial operating point's starting guess from ``.nodeset``: solved with those nodes held too.

    As ngspice, the ``.nodeset`` nodes are held for a first solve whose solution
    starts the real one (which holds only the ``.ic`` nodes); None without ``.nodeset``.
    """
    from circuitlab.analysis.nonlinear import _nodeset_hold, solve_dc

    nodeset = _nodeset_hold(system.flat)
    if not nodeset:
        return None
    guess, _ = solve_dc(system, b0, hold={**nodeset, **hold}, where="transient initial operating point")
    return guess


def _resolve_outputs(flat: Any, system: Any, nodes: Sequence[str] | None) -> tuple[list[str], list[int]]:
    if nodes is None:
        names = [f"v({node})" for node in flat.nodes]
        return names, list(range(len(flat.nodes)))
    names: list[str] = []
    indices: list[int] = []
    for raw in nodes:
        key = signal_key(raw)
        inner = key[2:-1]
        if key.startswith("i("):
            try:
                index = flat.branch_of(inner)
            except NetlistError:
                raise AnalysisError(f"no branch current {raw!r}: i() needs a voltage source, "
                                    "inductor or controlled voltage source") from None
        else:
            index = flat.node(inner)
            if index < 0:
                raise AnalysisError(f"{raw!r} is the ground node (always 0 V)")
        names.append(key)
        indices.append(index)
    return names, indices


def _source_specs(system: Any, waveforms: Mapping[str, Any] | None, step: float, stop: float) -> list[Any]:
    from circuitlab.analysis import waveforms as wf
    from circuitlab.analysis.nonlinear import _base_directory, circuit_env

    overrides = {}
    for name, value in (waveforms or {}).items():
        overrides[name.lower()] = value
    known = {s.path.lower() for s in system.sources}
    unknown = [name for name in overrides if name not in known]
    if unknown:
        raise AnalysisError(f"waveforms= names no independent source {unknown[0]!r} "
                            f"(sources: {', '.join(s.path for s in system.sources) or 'none'})")
    specs = []
    env = None
    base = _base_directory(system.flat)
    for k, source in enumerate(system.sources):
        override = overrides.get(source.path.lower())
        if override is not None:
            if isinstance(override, wf.WaveformSpec):
                specs.append(override)
            else:
                try:
                    times, values = override
                except (TypeError, ValueError):
                    raise AnalysisError(f"waveforms[{source.path!r}] must be (times, values) arrays "
                                        "or a WaveformSpec") from None
                specs.append(wf.pwl_from_arrays(times, values))
            continue
        waveform = source.element.waveform
        if waveform is None:
            specs.append(wf.constant(system.dc_values[k]))
            continue
        if env is None:
            env = circuit_env(system.flat.circuit)
        try:
            specs.append(wf.compile_waveform(waveform, element=source.path, step=step, stop=stop,
                                             env=env, base_directory=base,
                                             data_roots=system.flat.circuit.data_roots,
                                             data_roots_hint=system.flat.circuit.data_roots_hint))
        except CircuitlabError as error:  # NetlistError, ValueParseError (.param), AnalysisError
            origin = source.element.origin
            raise error.located(source=origin.source if origin else None,
                                line=origin.line if origin else None, element=source.path) from None
    return specs


def transient(
    circuit: Any,
    *,
    stop: float | None = None,
    step: float | None = None,
    start: float = 0.0,
    max_step: float | None = None,
    nodes: Sequence[str] | None = None,
    method: str = "trapezoidal",
    uic: bool | None = None,
    initial_conditions: Mapping[str, float] | None = None,
    waveforms: Mapping[str, Any] | None = None,
    values: Mapping[str, Any] | None = None,
    reltol: float | None = None,
    vntol: float | None = None,
    abstol: float | None = None,
    trtol: float | None = None,
    gmin: float | None = None,
    max_newton: int = 30,
    progress: Callable[[float], None] | None = None,
    engine: str = "builtin",
    timeout: float | None = None,
) -> TransientResult:
    """Transient response of ``circuit``.

    Parameters
    ----------
    circuit
        A :class:`~circuitlab.netlist.circuit.Circuit` or flattened circuit.
    stop
        Stop time (s); default from the netlist's ``.tran`` card.
    step
        Output step (s); also the default maximum internal step, as in
        ngspice's ``tran tstep tstop``.  Default from ``.tran``, else
        ``stop / 500``.  The result holds every accepted time point; use
        :meth:`TransientResult.resample` for a uniform grid.
    start
        Results before this time are dropped (SPICE ``tstart``).
    max_step
        Largest internal step; default ``min(step, (stop - start) / 50)`` (ngspice).
    nodes
        Signals to keep: node names or ``"v(node)"`` / ``"i(V1)"``; default
        every node voltage.
    method
        ``"trapezoidal"`` (default) or ``"bdf2"`` (Gear-2); ``.options
        method=gear`` in the netlist selects BDF2 too.
    uic
        Skip the operating point: start from ``.ic`` values (and grounded
        capacitors' ``ic=``), everything else at 0.  Default from ``.tran ... uic``.
    initial_conditions
        Node -> voltage, added to the netlist's ``.ic`` card.  Without
        ``uic`` these nodes are held during the operating point, as SPICE does.
    waveforms
        Source name -> ``(times, values)`` arrays (or a
        :class:`~circuitlab.analysis.waveforms.WaveformSpec`) replacing that
        source's waveform.
    values
        Element or ``.param`` substitutions (one circuit, no batch).
    reltol, vntol, abstol, trtol, gmin
        SPICE tolerances; defaults 1e-3, 1e-6 V, 1e-12 A, 7, 1e-12 S (or the
        netlist's ``.options``).
    max_newton
        Newton iterations per time step before the step is cut.
    progress
        Called with the fraction done (0..1) now and then.
    engine
        ``"builtin"`` (default) or ``"ngspice"``
        (:func:`circuitlab.analysis.engines.ngspice_transient`): ngspice takes
        stop, step, start, max_step, nodes, method, uic and ``values`` without
        arrays (``progress`` is called before and after the run), and refuses
        the other options in one line naming them.
    timeout
        Seconds before an ngspice run is stopped (ngspice only).

    Returns
    -------
    TransientResult
        ``metadata`` has the step statistics (accepted, rejected, Newton
        iterations, factorizations), the method and the timing.
    """
    if engines.check_engine(engine) == "ngspice":
        from circuitlab.analysis.nonlinear import circuit_env
        from circuitlab.netlist.directives import directive_cards

        # the .tran card's values are the defaults for both engines
        card = parse_tran_directive(directive_cards(circuit), circuit_env(circuit)) if hasattr(circuit, "directives") else {}
        return engines.ngspice_transient(
            circuit, stop=card.get("stop") if stop is None else stop,
            step=card.get("step") if step is None else step, start=start or card.get("start", 0.0),
            max_step=card.get("max_step") if max_step is None else max_step, nodes=nodes, method=method,
            uic=bool(card.get("uic")) if uic is None else uic, values=values, timeout=timeout, progress=progress, refused={
                "initial_conditions": initial_conditions, "waveforms": waveforms, "reltol": reltol,
                "vntol": vntol, "abstol": abstol, "trtol": trtol, "gmin": gmin,
                "max_newton": None if max_newton == 30 else max_newton})
    engines.refuse_options("transient", {"timeout": timeout}, engine="builtin",
                           why={"timeout": "only an ngspice run has a timeout"})
    from circuitlab.analysis.linear import prepare
    from circuitlab.analysis.nonlinear import DEFAULT_GMIN, build_system, circuit_env, solve_dc
    from circuitlab.netlist.directives import directive_cards

    started = _time.perf_counter()
    flat = prepare(circuit, values=values)
    directives = directive_cards(flat.circuit)
    tran = parse_tran_directive(directives, circuit_env(flat.circuit))
    options = _parse_options(directives)
    stop = tran.get("stop") if stop is None else stop
    if stop is None:
        raise AnalysisError("no stop time: give stop= or a .tran card")
    stop = float(stop)
    if not math.isfinite(stop) or stop <= 0:
        raise AnalysisError(f"the stop time must be positive (got {stop:g} s)")
    if step is None:
        step = tran.get("step", stop / 500)
    step = float(step)
    if not step > 0 or not math.isfinite(step):
        raise AnalysisError(f"the output step must be positive (got {step:g} s)")
    start = float(tran.get("start", start) if start == 0.0 else start)
    if not 0 <= start < stop:
        raise AnalysisError(f"the start time must lie in [0, stop) (got {start:g} s)")
    if max_step is None:
        max_step = tran.get("max_step")
    if max_step is None:
        max_step = min(step, (stop - start) / 50)
    max_step = float(max_step)
    if not max_step > 0:
        raise AnalysisError(f"the maximum step must be positive (got {max_step:g} s)")
    if step > stop - start:
        raise AnalysisError(
            f"the output step {step:g} s is longer than the simulated span {stop - start:g} s"
        )
    least_steps = (stop - start) / min(max_step, step)
    if least_steps > MAX_STEPS:
        raise AnalysisError(
            f"stop/step asks for at least {least_steps:.3g} time steps (limit {MAX_STEPS:.0e}, "
            "to keep memory bounded): use a larger step or max_step, or a shorter stop time"
        )
    if uic is None:
        uic = bool(tran.get("uic", False))
    method_name = (options.get("method", method) if method == "trapezoidal" else method).lower()
    if method_name not in METHODS:
        raise AnalysisError(f"unknown integration method {method!r} (use 'trapezoidal' or 'bdf2')")
    reltol = float(options.get("reltol", 1e-3) if reltol is None else reltol)
    vntol = float(options.get("vntol", 1e-6) if vntol is None else vntol)
    abstol = float(options.get("abstol", 1e-12) if abstol is None else abstol)
    trtol = float(options.get("trtol", 7.0) if trtol is None else trtol)
    gmin = float(options.get("gmin", DEFAULT_GMIN) if gmin is None else gmin)
    if min(reltol, vntol, abstol, trtol) <= 0:
        raise AnalysisError("tolerances must be positive")

    system = build_system(flat, gmin=gmin, sparse=None)  # sparse assembly for large circuits (the sparse kernel keeps it)
    n = system.size
    names, out_indices = _resolve_outputs(flat, system, nodes)
    require_memory(output_bytes(stop, max_step, len(names)),
                   f"the transient output ({stop / max_step:.3g} time points x {len(names) + 1} "
                   f"columns, stop {stop:g} s, largest step {max_step:g} s; use a larger step or "
                   "max_step, a shorter stop time or fewer nodes)")
    specs = _source_specs(system, waveforms, step, stop)
    source_now = np.array([spec.value(0.0) for spec in specs], dtype=float)
    env = circuit_env(flat.circuit) if flat.circuit.params else None
    try:
        ics = parse_initial_conditions(directives, env)
    except CircuitlabError as error:  # at the .ic card (parse_initial_conditions has only the text)
        from circuitlab.analysis.directives import directive_origin

        raise error.located(element=".ic", **directive_origin(flat.circuit, ".ic")) from None
    ics.update(initial_conditions or {})
    hold: dict[int, float] = {}
    for node, value in ics.items():
        index = flat.node(node)
        if index >= 0:
            hold[index] = float(value)
    # ------------------------------------------------------------ initial point
    if uic:
        x0 = np.zeros(n)
        for index, value in hold.items():
            x0[index] = value
        for element in flat.elements:
            initial = registry.initial_condition_kind(element.element)
            if initial == "voltage" and element.values.get("initial_condition") is not None:
                a, b = (flat.node(m) for m in element.nodes)
                v = float(element.values["initial_condition"])
                if b < 0 and a >= 0 and a not in hold:
                    x0[a] = v
                elif a < 0 and b >= 0 and b not in hold:
                    x0[b] = -v
                elif a >= 0 and b >= 0 and a not in hold:
                    x0[a] = x0[b] + v
            elif initial == "current" and element.values.get("initial_condition") is not None:
                x0[flat.branch_index[element.path.lower()][0]] = float(element.values["initial_condition"])
        op_info: dict[str, Any] = {"method": "uic"}
    else:
        b0 = system.rhs(source_now)
        guess = _nodeset_guess(system, b0, hold)
        x0, op_info = solve_dc(system, b0, hold=hold or None, initial=guess, reltol=1e-9, vntol=1e-12,
                               abstol=1e-18, where="transient initial operating point")
    result_time, result_values, stats = _integrate(
        system, specs, x0, stop=stop, max_step=max_step, method=METHODS[method_name],
        reltol=reltol, vntol=vntol, abstol=abstol, trtol=trtol, max_newton=max_newton,
        out_indices=out_indices, progress=progress)
    if not np.isfinite(result_values).all():
        _raise_not_finite(system, names, out_indices, result_time, result_values)
    if start > 0:
        keep = result_time >= start
        first = int(np.argmax(keep))
        if result_time[first] > start and first > 0:
            interpolated = result_values[first - 1] + (result_values[first] - result_values[first - 1]) * (
                (start - result_time[first - 1]) / (result_time[first] - result_time[first - 1]))
            result_time = np.concatenate([[start], result_time[keep]])
            result_values = np.vstack([interpolated[None, :], result_values[keep]])
        else:
            result_time = result_time[keep]
            result_values = result_values[keep]
    signals = {name: result_values[:, k] for k, name in enumerate(names)}
    metadata = {
        "engine": "circuitlab",
        "title": flat.circuit.title,
        "method": "bdf2" if METHODS[method_name] else "trapezoidal",
        "stop": stop,
        "step": step,
        "max_step": max_step,
        "uic": bool(uic),
        "operating_point": op_info.get("method"),
        "reltol": reltol,
        "vntol": vntol,
        "abstol": abstol,
        "trtol": trtol,
        **stats,
        "seconds": _time.perf_counter() - started,
    }
    return TransientResult(time=result_time, signals=signals, metadata=metadata)


def _integrate(system: Any, specs: Sequence[Any], x0: np.ndarray, *, stop: float, max_step: float,
               method: int, reltol: float, vntol: float, abstol: float, trtol: float,
               max_newton: int, out_indices: Sequence[int],
               progress: Callable[[float], None] | None) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    from circuitlab.analysis.waveforms import pack_waveforms

    from circuitlab.analysis import tran_state as kernel

    from circuitlab.analysis import tran_sparse

    n = system.size
    sparse = n >= tran_sparse.SPARSE_FROM
    loaded = _time.perf_counter()
    run, compile_count, kernel_build = _time_loop(system, sparse=sparse)
    import_seconds = _time.perf_counter() - loaded
    P = system.control_count
    Q = system.port_count
    packed = pack_waveforms(specs)
    S = len(specs)
    E = np.zeros((n, S))
    for source, row, coefficient in system.source_rows:
        E[row, source] += coefficient
    # G and C come dense, or as CSC matrices from a sparse MNA build; the sparse
    # strategy keeps them sparse (memory with the nonzeros), the dense one needs arrays
    given_sparse = tran_sparse.is_sparse(system.G)
    dyn = _dynamic_columns(system.C).astype(np.int64)
    r = dyn.size
    lte_port = _charged_controls(system)
    abstol_dyn = np.where(system.is_node[dyn], vntol, abstol).astype(float)
    # a reference conductance across each junction moves to the linear part (and is
    # subtracted from the device current): the matrix stays regular for nodes that
    # connect only through diodes (series strings, bridges)
    gref = np.zeros(Q)
    gref_ctrl = np.full(Q, -1, dtype=np.int64)
    reference_stamps: list[tuple[int, int, float]] = []
    for o, j in _junction_outputs(system):
        gref[o] = _JUNCTION_REFERENCE_CONDUCTANCE
        gref_ctrl[o] = j
        for a, sa in ((system.plus[j], 1.0), (system.minus[j], -1.0)):
            for b, sb in ((system.plus[j], 1.0), (system.minus[j], -1.0)):
                if a >= 0 and b >= 0:
                    reference_stamps.append((int(a), int(b), sa * sb * gref[o]))
    if sparse:
        from circuitlab.analysis.csc import as_csc, from_triplets

        rows, columns, stamp_values = (np.array([stamp[k] for stamp in reference_stamps])
                                       for k in range(3))
        system_G = as_csc(system.G) + from_triplets(rows, columns, stamp_values.astype(float), n)
        system_C = as_csc(system.C)
    else:
        system_G = np.array(system.G.toarray() if given_sparse else system.G, dtype=float, order="C")
        for a, b, value in reference_stamps:
            system_G[a, b] += value
        system_C = np.ascontiguousarray(system.C.toarray() if given_sparse else system.C, dtype=float)
    U = None if sparse else np.ascontiguousarray(system_C[:, dyn], dtype=float)
    h_min = max(max_step * 1e-9, 1e-18)
    opts = np.array([reltol, vntol, trtol, max_step, h_min, stop, abstol,
                     min(reltol, 1e-6), min(vntol, 1e-9)], dtype=float)
    has_state = any(getattr(device.module, "accept", None) is not None for device in system.devices)
    iopts = np.array([method, max_newton, int(has_state)], dtype=np.int64)
    fstate = np.zeros(kernel.F.SIZE)
    istate = np.zeros(kernel.I.SIZE, dtype=np.int64)
    fstate[kernel.F.T] = 0.0
    fstate[kernel.F.H_NEXT] = max_step / 16.0
    fstate[kernel.F.NEXT_BREAK] = -1.0
    istate[kernel.I.RESTART] = 1
    istate[kernel.I.HISTORY] = 1
    istate[kernel.I.FAIL_PORT] = -1
    istate[kernel.I.FAIL_UNKNOWN] = -1
    y_hist = np.zeros((3, r))
    y_hist[:] = x0[dyn]
    ydot = np.zeros(r)
    h_hist = np.full(2, max_step)
    u0 = system.port_voltages(x0) if P else np.zeros(0)
    u_hist = np.zeros((3, P))
    q_hist = np.zeros((3, Q))
    if P:
        _, _, q0, _ = system.evaluate(u0)
        u_hist[:] = u0
        q_hist[:] = q0
    iq = np.zeros(Q)
    K = _CACHE_SLOTS
    outs = np.array(out_indices, dtype=np.int64)
    O = outs.size
    c_key = np.full(K, -1.0)
    c_s = np.zeros((K, P, Q))
    c_yz = np.zeros((K, r, Q))
    c_zo = np.zeros((K, O, Q))
    if sparse:
        require_memory(tran_sparse.sparse_bytes(n, int((abs(system_G) + abs(system_C)).nnz), r, P, Q, O, K),
                       f"the sparse transient factors ({n} unknowns, {K} factorizations)")
    else:
        require_memory(tran_sparse.dense_bytes(n, S, r, P, Q, O, K),
                       f"the dense transient projections ({n} unknowns, {r} dynamic, {K} factorizations)")
        c_pyv = np.zeros((K, r, S))
        c_pyz = np.zeros((K, r, r))
        c_puv = np.zeros((K, P, S))
        c_puz = np.zeros((K, P, r))
        c_pov = np.zeros((K, O, S))
        c_poz = np.zeros((K, O, r))
    capacity = int(stop / max_step * 1.02) + 1024
    out_t = np.empty(capacity)
    out_v = np.empty((capacity, O))
    out_t[0] = 0.0
    out_v[0] = x0[outs]
    istate[kernel.I.OUT_COUNT] = 1
    cursor = np.zeros(S, dtype=np.int64)
    N = np.ascontiguousarray(system.injection.reshape(n, Q), dtype=float)
    parameters = np.array(system.parameters.reshape(len(system.devices), -1)
                          if system.devices else np.zeros((0, 1)), dtype=float, order="C")
    for d, device in enumerate(system.devices):  # state memory starts from the operating point
        accept = getattr(device.module, "accept", None)
        if accept is not None:
            c0, c1 = system.control_offsets[d], system.control_offsets[d + 1]
            accept(u0[c0:c1], parameters[d])
    # one type per argument (int64 / float64, C order): one compiled signature, and the
    # one the ahead-of-time build has
    ports = [np.ascontiguousarray(array, dtype=np.int64)
             for array in (system.plus, system.minus, system.kinds)]
    offsets = [np.ascontiguousarray(array, dtype=np.int64)
               for array in (system.control_offsets, system.output_offsets)]
    sources = [np.ascontiguousarray(array, dtype=dtype) for array, dtype in (
        (packed.kind, np.int64), (packed.parameters, float), (packed.offset, np.int64),
        (packed.length, np.int64), (packed.reset, np.int64), (packed.times, float),
        (packed.values, float))]
    if sparse:
        from circuitlab.analysis.csc import column_arrays

        factors = tran_sparse.SparseFactors(system_G, system_C, N, dyn, ports[0], ports[1], outs, K)
        # the kernel's CSC arrays of the sources' columns E and of C's dynamic columns C[:, dyn]
        linear_in = column_arrays(E) + column_arrays(system_C, dyn)
        work = tuple(np.zeros(n) for _ in range(3))

        def step(target: float) -> int:
            return run(*factors.arrays(), *linear_in, dyn, *ports,
                       parameters, *offsets, lte_port, gref, gref_ctrl, *sources, cursor, abstol_dyn, opts,
                       iopts, fstate, istate, y_hist, ydot, h_hist, u_hist, q_hist, iq,
                       c_key, c_s, c_yz, c_zo, *work, out_t, out_v, outs, target)
    else:
        def step(target: float) -> int:
            return run(system_G, system_C, E, U, N, dyn, *ports,
                       parameters, *offsets, lte_port, gref, gref_ctrl, *sources, cursor, abstol_dyn, opts,
                       iopts, fstate, istate, y_hist, ydot, h_hist, u_hist, q_hist, iq,
                       c_key, c_pyv, c_pyz, c_puv, c_puz, c_s, c_yz, c_pov, c_poz, c_zo,
                       out_t, out_v, outs, target)
    chunks = 64 if progress is not None else 8
    chunk = stop / chunks
    misses_before = compile_count()
    kernel_started = _time.perf_counter()
    first_call_seconds = None
    target = min(stop, chunk)
    while True:
        call_started = _time.perf_counter()
        with _without_scipy_linalg(first_call_seconds is None and kernel_build == "jit"):
            status = step(target)
        if first_call_seconds is None:
            first_call_seconds = _time.perf_counter() - call_started
        if status == kernel.STATUS.DONE:
            break
        if status == kernel.STATUS.FACTOR:
            slot = int(istate[kernel.I.FACTOR_SLOT])
            if not factors.factor(slot, float(fstate[kernel.F.FACTOR_A0]), c_key, c_s, c_yz, c_zo):
                status = kernel.STATUS.SINGULAR
                fstate[kernel.F.FAIL_TIME] = fstate[kernel.F.T]
                _raise_failure(system, status, fstate, istate, kernel)
            continue
        if status == kernel.STATUS.CHUNK:
            if progress is not None:
                progress(fstate[kernel.F.T] / stop)
            target = min(stop, target + chunk)
            continue
        if status == kernel.STATUS.FULL:
            extra = max(capacity // 2, 1024)
            out_t = np.concatenate([out_t, np.empty(extra)])
            out_v = np.concatenate([out_v, np.empty((extra, O))])
            capacity += extra
            continue
        _raise_failure(system, status, fstate, istate, kernel)
    if progress is not None:
        progress(1.0)
    count = int(istate[kernel.I.OUT_COUNT])
    compiled = compile_count() > misses_before
    stats = {
        "accepted_steps": int(istate[kernel.I.ACCEPTED]),
        "rejected_steps": int(istate[kernel.I.REJECTED]),
        "lte_rejections": int(istate[kernel.I.LTE_REJECTED]),
        "newton_iterations": int(istate[kernel.I.NEWTON]),
        "factorizations": int(istate[kernel.I.FACTORIZATIONS]),
        "unknowns": n,
        "nonlinear_ports": Q,
        "nonlinear_controls": P,
        "kernel_import_seconds": import_seconds,
        "kernel_first_call_seconds": first_call_seconds,
        "kernel_seconds": _time.perf_counter() - kernel_started,
        "kernel_compiled": compiled,
        "kernel_build": kernel_build,
        "kernel_strategy": "sparse" if sparse else "dense",
    }
    return out_t[:count].copy(), out_v[:count].copy(), stats


def _dynamic_columns(C: Any) -> np.ndarray:
    """Indices of the columns of ``C`` (dense or sparse) that hold a nonzero: the dynamic unknowns."""
    from circuitlab.analysis import tran_sparse

    if tran_sparse.is_sparse(C):
        from circuitlab.analysis.csc import as_csc

        return as_csc(C).nonzero_columns()
    return np.flatnonzero(np.any(C != 0, axis=0))


def _charged_controls(system: Any) -> np.ndarray:
    """1 for every control a device charge depends on (its voltage joins the LTE estimate).

    Probed at a few control voltages: a diode with CJO = TT = 0, or an op-amp stage,
    holds no charge, and its voltage then does not limit the time step.
    """
    flags = np.zeros(system.control_count, dtype=np.int64)
    for probe in (0.0, 0.5, -1.0):
        _, _, _, cq = system.evaluate(np.full(system.control_count, probe))
        flags |= np.any(cq != 0, axis=0).astype(np.int64)
    return flags


def _junction_outputs(system: Any) -> list[tuple[int, int]]:
    """``(output, control)`` pairs where an output is the current across its own control.

    Such an output (a junction current from ``plus`` to ``minus``) gets the reference
    conductance of :func:`_integrate`; an output into a branch row (the op-amp) does not.
    """
    pairs = []
    for d, device in enumerate(system.devices):
        c0, o0 = int(system.control_offsets[d]), int(system.output_offsets[d])
        for k, column in enumerate(device.injections):
            for j, (plus, minus) in enumerate(device.controls):
                expected = {node: sign for node, sign in ((plus, -1.0), (minus, 1.0)) if node >= 0}
                if column and column == expected:
                    pairs.append((o0 + k, c0 + j))
                    break
    return pairs


def _time_loop(system: Any = None, *, sparse: bool = False) -> tuple[Callable[..., int], Callable[[], int], str]:
    """The compiled time loop: built ahead of time when installed and current, else numba's.

    ``sparse`` selects the loop on sparse factors (``run_sparse``) instead of dense ones.

    A registry with devices beyond the built-in ones (a plug-in or a test device)
    always takes numba's loop compiled for that registry.

    Returns
    -------
    tuple
        ``(run, compile_count, build)``: the loop, a count of the compilations
        it has needed so far in this process, and ``"ahead-of-time"`` or ``"jit"``.
    """
    from circuitlab import devices
    from circuitlab.analysis import precompiled

    extended = tuple(devices.DEVICES) != devices.BUILTIN
    module = None if extended else precompiled.load()
    if module is not None:
        return precompiled.checked_run(module, sparse=sparse), lambda: 0, "ahead-of-time"
    from circuitlab.analysis import tran_kernel

    if extended:
        run = tran_kernel.run_for(devices.DEVICES.values(), sparse=sparse)
    else:
        run = tran_kernel.run_sparse if sparse else tran_kernel.run
    return (run, lambda: sum(run.stats.cache_misses.values()), "jit")


@contextlib.contextmanager
def _without_scipy_linalg(active: bool):
    """Keep numba from importing scipy.linalg while it loads the cached kernel.

    The first numba compilation or cache load in a process imports all of
    numba's implementation registries; one of them probes for BLAS by
    importing ``scipy.linalg`` (about 0.3-0.4 s here), which the transient
    kernel never uses.  While the kernel loads, ``scipy.linalg`` is marked
    unavailable, so numba records "no BLAS" (its only effect: ``np.convolve``
    and ``np.correlate`` compiled later in the same process use a plain loop;
    ``np.dot`` and ``np.linalg`` still find scipy when they are compiled).
    Nothing changes when scipy.linalg is already imported.
    """
    if not active or "scipy.linalg" in sys.modules or "numba.np.arraymath" in sys.modules:
        yield
        return
    sys.modules["scipy.linalg"] = None  # type: ignore[assignment]
    try:
        yield
    finally:
        if sys.modules.get("scipy.linalg", 0) is None:
            del sys.modules["scipy.linalg"]


def _raise_not_finite(system: Any, names: Sequence[str], out_indices: Sequence[int],
                      time: np.ndarray, values: np.ndarray) -> None:
    """Refuse a transient whose saved signals overflow (never write ``inf`` samples)."""
    bad = ~np.isfinite(values)
    columns = np.flatnonzero(bad.any(axis=0))
    column = int(columns[0])
    row = int(np.flatnonzero(bad[:, column])[0])
    shown = ", ".join(names[int(k)] for k in columns[:6]) + (f" and {columns.size - 6} more"
                                                               if columns.size > 6 else "")
    element = system.element_at(int(out_indices[column]))
    raise AnalysisError(f"the transient solution is not finite at {shown} from t = {time[row]:.6g} s: "
                        "it overflows floating point (about 1.8e308); check source amplitudes and "
                        "element values near the floating-point limits",
                        element=element, **system.location(element))


def _raise_failure(system: Any, status: int, fstate: np.ndarray, istate: np.ndarray, kernel: Any) -> None:
    when = fstate[kernel.F.T]
    if status == kernel.STATUS.SINGULAR:
        raise AnalysisError(f"singular transient matrix at t = {when:.6g} s: check for floating "
                            "nodes, loops of sources or capacitor-only cut sets",
                            source=system.flat.circuit.source)
    port = int(istate[kernel.I.FAIL_PORT])
    unknown = int(istate[kernel.I.FAIL_UNKNOWN])
    element = None
    where = ""
    reason = "no convergence"
    if 0 <= port < system.control_count:  # the kernel reports the worst control
        device = int(np.searchsorted(system.control_offsets, port, side="right") - 1)
        first = int(system.output_offsets[device])
        local = port - int(system.control_offsets[device])
        output = system.ports[min(first + local, int(system.output_offsets[device + 1]) - 1)]
        element = output.element
        node_index = int(system.plus[port])
        reason = f"Newton does not converge for the {output.label}"
        if node_index >= 0:
            where = f" at {system.describe_unknown(node_index)}"
    elif unknown >= 0:
        reason = "the local truncation error stays above tolerance"
        dyn = _dynamic_columns(system.C)
        if unknown < dyn.size:
            unknown = int(dyn[unknown])
        else:  # a control voltage
            unknown = int(system.plus[unknown - dyn.size])
        where = f" at {system.describe_unknown(unknown)}"
        element = system.element_at(unknown)
    raise ConvergenceError(f"time step too small at t = {when:.6g} s: {reason}{where}",
                           element=element, **system.location(element))
