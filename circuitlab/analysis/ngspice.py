"""ngspice as a second engine: run the same circuit in ngspice and read the results back.

The results are the builtin engine's result objects, so a design is cross-checked with one
flag (``--engine ngspice``).  How the deck is written and run, and how names map to
ngspice's: docs/simulation.md, "ngspice as a second engine".

Examples
--------
>>> from circuitlab.netlist.circuit import Circuit
>>> rc = Circuit.from_spice("rc\\nV1 in 0 ac 1\\nR1 in out 1k\\nC1 out 0 1u\\n")
>>> result = ngspice_ac(rc, node="out", fstart=1, fstop=1e3, points_per_decade=10)  # doctest: +SKIP
>>> result.frequency.size  # doctest: +SKIP
31
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from circuitlab.analysis.sweep_text import parse_sweep
from circuitlab.analysis.ngspice_deck import (
    DECK_FILE,
    check_outputs,
    control_name,
    ideal_opamps_for_ngspice,
    private_run,
    write_deck,
)
from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError, CircuitlabError, EngineError
from circuitlab.netlist import registry
from circuitlab.netlist.circuit import Circuit, FlatCircuit, is_ground

__all__ = [
    "DEFAULT_TIMEOUT",
    "RawPlot",
    "find_ngspice",
    "ngspice_version",
    "ngspice_deck",
    "run_ngspice",
    "read_raw",
    "read_raw_plots",
    "ngspice_ac",
    "ngspice_op",
    "ngspice_dc",
    "ngspice_tran",
    "parse_sweep",
]

#: Seconds an ngspice run may take before it is stopped.
DEFAULT_TIMEOUT = 120.0

# Lines that mean the run failed, and warnings that explain a failure (or are harmless
# when ngspice recovered, e.g. by gmin stepping, and still wrote its results).
_ERROR_RE = re.compile(r"^\s*(error|fatal)\b|simulation interrupted|simulation\(s\) aborted|"
                       r"solution failed", re.IGNORECASE)
_TROUBLE_RE = re.compile(r"singular matrix|timestep too small|iteration limit|failed", re.IGNORECASE)


# ------------------------------------------------------------------ running
def find_ngspice() -> str:
    """Path of the ngspice executable; :class:`EngineError` when it is not on ``PATH``."""
    path = shutil.which("ngspice")
    if path is None:
        raise EngineError("ngspice is not installed (install it, e.g. `apt-get install ngspice`)")
    return path


def ngspice_version() -> str:
    """The ngspice version string, e.g. ``"ngspice-39"``."""
    executable = find_ngspice()
    try:
        completed = subprocess.run([executable, "-v"], capture_output=True, text=True, timeout=30,
                                   stdin=subprocess.DEVNULL)
    except (OSError, subprocess.TimeoutExpired) as error:
        raise EngineError(f"cannot run ngspice: {error}") from None
    match = re.search(r"ngspice-\S+", completed.stdout + completed.stderr)
    return match.group() if match else "ngspice (unknown version)"


def _inline_pwl_files(circuit: Circuit) -> Circuit:
    """``PWL(file=...)`` sources with the file's points written inline (ngspice has no file option).

    The file is found as the builtin engine finds it
    (:func:`circuitlab.analysis.waveforms.compile_waveform`): next to the
    netlist first, then relative to the working folder.
    """
    from circuitlab.analysis.waveforms import read_pwl_file
    from circuitlab.netlist.circuit import resolve_data_file
    from circuitlab.expressions import Expression

    source = circuit.source
    base = Path(source).resolve().parent if source and Path(source).is_file() else None

    def inline(element: Any) -> Any:
        waveform = getattr(element, "waveform", None)
        if waveform is None or waveform.function.upper() != "PWL":
            return element
        names = [value for key, value in waveform.options if key.lower() == "file"]
        if not names:
            return element
        try:
            path = resolve_data_file(names[0], base, circuit.data_roots, circuit.data_roots_hint)
            times, values = read_pwl_file(path)
        except CircuitlabError as error:
            origin = element.origin
            raise error.located(source=origin.source if origin else None,
                                line=origin.line if origin else None, element=element.name) from None
        points = tuple(Expression.constant(float(x)) for pair in zip(times, values) for x in pair)
        options = tuple((k, v) for k, v in waveform.options if k.lower() != "file")
        return replace(element, waveform=replace(waveform, arguments=points, options=options))

    elements = tuple(inline(e) for e in circuit.elements)
    subcircuits = tuple(replace(s, elements=tuple(inline(e) for e in s.elements))
                        for s in circuit.subcircuits)
    if elements == circuit.elements and subcircuits == circuit.subcircuits:
        return circuit
    return replace(circuit, elements=elements, subcircuits=subcircuits)


def ngspice_deck(circuit: Circuit, control: Sequence[str]) -> str:
    """The deck ngspice runs: the circuit written by circuitlab, its analyses replaced by ``control``.

    Written by :func:`circuitlab.analysis.ngspice_deck.write_deck`, with ``PWL(file=...)``
    points inline (ngspice 39 reads no PWL file).

    Parameters
    ----------
    circuit
        The circuit to simulate.
    control
        ``.control`` lines, put between ``set filetype=binary`` and ``quit``.

    Returns
    -------
    str
        The deck text, ending in ``.end``.

    Raises
    ------
    circuitlab.errors.EngineError
        A name or card that may not reach ngspice, in one located line.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> print(ngspice_deck(Circuit.from_spice("rc\\nV1 in 0 ac 1\\nR1 in out 1k\\n.ac dec 10 1 1k\\n"), ["op"]))
    circuitlab deck
    V1 in 0 ac 1
    R1 in out 1k
    .control
    set filetype=binary
    op
    quit
    .endc
    .end
    """
    return write_deck(_inline_pwl_files(circuit), control)


def _first_line(lines: list[str], pattern: re.Pattern[str]) -> str | None:
    for index, line in enumerate(lines):
        if line and pattern.search(line):
            if line.endswith(":"):  # "Error on line 4 or its substitute:" / the card / the reason
                line = " ".join([line, ": ".join(more for more in lines[index + 1:index + 3] if more)])
            return " ".join(line.split())
    return None


def _diagnose(output: str, results_missing: bool) -> str | None:
    """One line saying why an ngspice run failed, or ``None`` when it did not."""
    lines = [line.strip() for line in output.splitlines()]
    error = _first_line(lines, _ERROR_RE)
    trouble = _first_line(lines, _TROUBLE_RE)
    if error is None and not results_missing:
        return None
    if error is None:
        return trouble
    if trouble is not None and "singular" in trouble.lower() and trouble not in error:
        return f"{error} ({trouble})"
    return error


def run_ngspice(
    circuit: Circuit,
    control: Sequence[str],
    *,
    outputs: Sequence[str],
    timeout: float = DEFAULT_TIMEOUT,
) -> dict[str, list["RawPlot"]]:
    """Run ngspice on ``circuit`` with the control lines ``control``.

    ngspice runs in a private temporary folder, without init files
    (:func:`circuitlab.analysis.ngspice_deck.private_run`).

    Parameters
    ----------
    circuit
        The circuit to simulate (see :func:`ngspice_deck`).
    control
        ``.control`` lines; each ``{raw:NAME}`` becomes a raw file in that folder.
    outputs
        The ``NAME`` s whose raw files are read back (several plots each with ``set appendwrite``).
    timeout
        Seconds before ngspice is stopped.

    Returns
    -------
    dict
        ``{NAME: [RawPlot, ...]}`` for every name of ``outputs``.

    Raises
    ------
    EngineError
        When ngspice is not installed, reports an error (its first error line is
        quoted), writes no result, or takes longer than ``timeout`` seconds.
    """
    check_outputs(outputs)
    executable = find_ngspice()
    raw_files = {name: f"{name}.raw" for name in outputs}  # named by circuitlab, in the folder
    lines = []
    for line in control:
        for name, file_name in raw_files.items():
            line = line.replace("{raw:" + name + "}", file_name)
        lines.append(line)
    deck = ngspice_deck(circuit, lines)
    with tempfile.TemporaryDirectory(prefix="circuitlab-ngspice-") as folder:
        Path(folder, DECK_FILE).write_text(deck, encoding="ascii")
        arguments, environment = private_run(executable, folder)
        try:
            completed = subprocess.run(
                arguments, cwd=folder, env=environment, capture_output=True, text=True,
                errors="replace", timeout=timeout, stdin=subprocess.DEVNULL,
            )
        except subprocess.TimeoutExpired:
            raise EngineError(f"ngspice did not finish within {timeout:g} s (timeout)") from None
        except OSError as error:
            raise EngineError(f"cannot run ngspice: {error.strerror}") from None
        output = completed.stderr + "\n" + completed.stdout
        raw_paths = {name: os.path.join(folder, file_name) for name, file_name in raw_files.items()}
        missing = [name for name, path in raw_paths.items() if not os.path.isfile(path)]
        detail = _diagnose(output, bool(missing) or completed.returncode != 0)
        if detail is not None or missing or completed.returncode != 0:
            if detail is None:
                detail = f"no result written (exit status {completed.returncode})"
            raise EngineError(f"ngspice failed: {detail}")
        return {name: read_raw_plots(path) for name, path in raw_paths.items()}


# ------------------------------------------------------------------ raw files
@dataclass(frozen=True)
class RawPlot:
    """One plot of an ngspice raw file.

    Attributes
    ----------
    title, plotname
        Header fields (``plotname`` is e.g. ``"AC Analysis"``).
    names
        Vector names in file order, lower case (``"frequency"``, ``"v(out)"``, ``"i(v1)"``).
    data
        Array of shape ``(n_vectors, n_points)``, complex for AC plots.
    """

    title: str
    plotname: str
    names: tuple[str, ...]
    data: np.ndarray

    def vector(self, name: str) -> np.ndarray:
        """The vector called ``name`` (case-insensitive)."""
        key = name.lower()
        try:
            return self.data[self.names.index(key)]
        except ValueError:
            raise EngineError(f"ngspice wrote no vector {name!r} "
                              f"(it wrote: {', '.join(self.names)})") from None

    def has(self, name: str) -> bool:
        """Whether the plot has a vector called ``name``."""
        return name.lower() in self.names


def read_raw(path: str | Path) -> RawPlot:
    """The first plot of an ngspice raw file.

    Parameters
    ----------
    path
        The raw file (binary or ASCII).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "op.raw"
    >>> _ = path.write_text("Title: divider\\nPlotname: Operating Point\\nFlags: real\\nNo. Variables: 2\\n"
    ...                     "No. Points: 1\\nVariables:\\n 0 v(in) voltage\\n 1 v(out) voltage\\n"
    ...                     "Values:\\n 0 2.0\\n 1.5\\n")
    >>> plot = read_raw(path)
    >>> plot.plotname, plot.names, plot.vector("V(out)")
    ('Operating Point', ('v(in)', 'v(out)'), array([1.5]))
    """
    return read_raw_plots(path)[0]


def read_raw_plots(path: str | Path) -> list[RawPlot]:
    """Every plot of an ngspice raw file, in file order (``set appendwrite`` puts several in one).

    Parameters
    ----------
    path
        The raw file (binary or ASCII); :class:`EngineError` when empty or truncated.
    """
    data = Path(path).read_bytes()
    plots: list[RawPlot] = []
    position = 0
    while position < len(data) and data[position:].strip():
        plot, position = _read_plot(data, position, path)
        plots.append(plot)
    if not plots:
        raise EngineError(f"empty ngspice raw file {path}")
    return plots


def _read_plot(data: bytes, position: int, path: str | Path) -> tuple[RawPlot, int]:
    header: dict[str, str] = {}
    names: list[str] = []
    in_variables = False
    while True:
        end = data.find(b"\n", position)
        if end < 0:
            raise EngineError(f"truncated ngspice raw file {path}")
        line = data[position:end].decode("latin-1")
        position = end + 1
        stripped = line.strip()
        lower = stripped.lower()
        if lower in ("binary:", "values:"):
            kind = lower[:-1]
            break
        if in_variables and line[:1] in ("\t", " ") and stripped:
            fields = stripped.split()
            names.append(fields[1].lower())
            continue
        if not stripped:
            continue
        key, _, value = line.partition(":")
        header[key.strip().lower()] = value.strip()
        in_variables = key.strip().lower() == "variables"
    count = int(header["no. variables"])
    points = int(header["no. points"])
    complex_data = "complex" in header.get("flags", "").lower()
    if len(names) != count:
        raise EngineError(f"ngspice raw file {path}: expected {count} variables, read {len(names)}")
    if kind == "binary":
        width = 2 if complex_data else 1
        size = points * count * width
        values = np.frombuffer(data, dtype="<f8", count=size, offset=position)
        position += 8 * size
        values = values.reshape(points, count, width)
        array = values[..., 0] + 1j * values[..., 1] if complex_data else values[..., 0].copy()
    else:
        array = np.zeros((points, count), dtype=complex if complex_data else float)
        for point in range(points):
            for variable in range(count):
                fields: list[str] = []
                while not fields:  # points are separated by blank lines
                    if position >= len(data):
                        raise EngineError(f"truncated ngspice raw file {path}")
                    end = data.find(b"\n", position)
                    end = len(data) if end < 0 else end
                    fields = data[position:end].decode("latin-1").split()
                    position = end + 1
                token = fields[-1]  # the first line of a point starts with its index
                if complex_data:
                    real, _, imag = token.partition(",")
                    array[point, variable] = complex(float(real), float(imag or 0.0))
                else:
                    array[point, variable] = float(token)
    plot = RawPlot(title=header.get("title", ""), plotname=header.get("plotname", ""),
                   names=tuple(names), data=np.ascontiguousarray(array.T))
    return plot, position


# ------------------------------------------------------------------ names
def _node_vector(node: str) -> str:
    return f"v({node.lower()})"


def _output_element(model_name: str) -> str:
    """Name of the element driving ``out`` inside a library op-amp subcircuit."""
    from circuitlab.models.opamps import lookup

    model = lookup(model_name)
    if model is not None:
        for line in model.spice.splitlines():
            fields = line.split()
            if len(fields) >= 2 and fields[0][0].upper() in "EBHV" and fields[1].lower() == "out":
                return fields[0]
    raise EngineError(f"cannot find the output element of op-amp model {model_name!r}")


def _branch_vector(flat_element: Any) -> list[str]:
    """Candidate ngspice names of the branch current of a flat element."""
    path = flat_element.path.lower()
    element = flat_element.element
    if registry.is_opamp(element):
        inner = _output_element(element.model).lower()
        return [f"i({inner[0]}.{path}.{inner})", f"i({path}.{inner})"]
    if registry.device_kind(element) == "behavioral":
        # ngspice 39 runs E/H POLY as an XSPICE poly model (i(a$poly$e1)), E VALUE and B as B sources
        designator = path.rpartition(".")[2][:1]
        base = f"{designator}.{path}" if "." in path else path
        return [f"i({base})", f"i(a$poly${base})", f"i({path})"]
    # ngspice runs an E/F/G/H POLY card as an XSPICE "a$poly$" instance named by its card
    poly = f"i(a$poly${path.rsplit('.', 1)[-1][0]}.{path})" if "." in path else f"i(a$poly${path})"
    if "." in path:
        letter = element.letter.lower()
        return [f"i({letter}.{path})", f"i({path})", poly]
    return [f"i({path})", poly]


def _check_nodes(flat: FlatCircuit, nodes: Sequence[str | None]) -> None:
    for node in nodes:
        if node is not None:
            flat.node(node)  # raises TopologyError for an unknown node


def _number(value: float) -> str:
    return repr(float(value))


# ------------------------------------------------------------------ analyses
def ngspice_ac(
    circuit: Circuit,
    *,
    node: str,
    reference: str | None = None,
    fstart: float = 1.0,
    fstop: float = 1e6,
    points_per_decade: int = 50,
    ideal_opamps: bool = False,
    timeout: float = DEFAULT_TIMEOUT,
):
    """AC sweep ``ac dec`` in ngspice of ``V(node) - V(reference)`` of the netlist's AC sources.

    Parameters
    ----------
    circuit
        The circuit (its own analysis cards are ignored).
    node, reference
        Output node and optional reference node.
    fstart, fstop, points_per_decade
        The ``ac dec points_per_decade fstart fstop`` sweep: the frequencies of
        :func:`circuitlab.analysis.ac.frequency_grid` (checked the same way;
        the number of decades is ``log10(fstop) - log10(fstart)``, finite for
        any span).
    ideal_opamps
        Replace every op-amp by the ideal library model ``OPAMP_IDEAL`` (ngspice
        approximates the nullor of the builtin engine with a gain of 1e9).
    timeout
        Seconds before the run is stopped.

    Returns
    -------
    circuitlab.analysis.ac.AcResult
        The builtin engine's result object; ``zpk()`` and ``to_control()``
        raise because ngspice gives samples, not poles and zeros.

    Raises
    ------
    AnalysisError
        A bad grid (as :func:`~circuitlab.analysis.ac.frequency_grid`), or a
        span whose ratio ``fstop / fstart`` overflows a float (above about
        308 decades), which ngspice 39 cannot sweep.
    EngineError
        ngspice missing, failing or timing out.
    """
    import math

    from circuitlab.analysis.frequencies import frequency_grid
    from circuitlab.analysis.results_ac import AcResult

    if not (fstart > 0 and fstop > fstart):
        raise AnalysisError(f"need 0 < fstart < fstop (got fstart={fstart}, fstop={fstop})")
    if int(points_per_decade) != points_per_decade or points_per_decade < 1:
        raise AnalysisError(f"points per decade must be a whole number >= 1 (got {points_per_decade})")
    frequency_grid(fstart, fstop, points_per_decade)  # the builtin grid's checks: finite, point count
    if ideal_opamps:
        from circuitlab.analysis.linear import ideal_opamp_circuit

        circuit = ideal_opamps_for_ngspice(ideal_opamp_circuit(circuit))
    flat = circuit.flatten()
    _check_nodes(flat, [node, reference])
    vectors = [n for n in (node, reference) if n is not None and not is_ground(n)]
    if not vectors:
        raise AnalysisError(f"output V({node}) is identically zero (ground)")
    # decades as a difference of logarithms: fstop / fstart overflows for a huge span (1e-300..1e300)
    decades = math.log10(fstop) - math.log10(fstart)
    if not math.isfinite(fstop / fstart):
        raise AnalysisError(
            f"ngspice cannot sweep {decades:.0f} decades (fstart={fstart:g}, fstop={fstop:g}): "
            "its ratio fstop/fstart overflows a float, too wide for the ngspice engine (ngspice 39 "
            "writes no result); use the builtin engine, or a span below 1e308")
    steps = int(math.floor(decades * points_per_decade + 1e-9))
    # ngspice 39 never finishes an `ac dec` sweep shorter than one step, and `ac lin 2` gives
    # one point: take the two ends of `ac lin 3` (the builtin grid is the two ends too)
    sweep = f"dec {int(points_per_decade)}" if steps >= 1 else "lin 3"
    control = [
        f"ac {sweep} {_number(fstart)} {_number(fstop)}",
        _write_command("{raw:ac}", [[_node_vector(n)] for n in vectors]),
    ]
    plot = run_ngspice(circuit, control, outputs=["ac"], timeout=timeout)["ac"][0]
    keep = slice(None) if steps >= 1 else [0, -1]
    frequency = np.real(plot.vector("frequency")).astype(float)[keep]
    response = np.zeros(frequency.shape, dtype=complex)
    if not is_ground(node):
        response = response + plot.vector(_node_vector(node))[keep]
    if reference is not None and not is_ground(reference):
        response = response - plot.vector(_node_vector(reference))[keep]
    return AcResult(frequency=frequency, response=response, node=node, reference=reference,
                    source=None, title=circuit.title, metadata={"engine": "ngspice"})


def ngspice_op(circuit: Circuit, *, timeout: float = DEFAULT_TIMEOUT):
    """DC operating point in ngspice, in circuitlab's unknown order and SPICE's current signs.

    Parameters
    ----------
    circuit
        The circuit (linear or not).
    timeout
        Seconds before ngspice is stopped.

    Returns
    -------
    circuitlab.analysis.results_op.OperatingPoint
        With ``info["engine"] == "ngspice"``.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> divider = Circuit.from_spice("divider\\nV1 in 0 2\\nR1 in out 1k\\nR2 out 0 3k\\n")
    >>> float(ngspice_op(divider).voltage("out"))  # 2 V * 3k / (1k + 3k)
    1.5
    """
    from circuitlab.analysis.results_op import OperatingPoint

    flat = circuit.flatten()
    plot = run_ngspice(circuit, ["op", "write {raw:op} all"], outputs=["op"], timeout=timeout)["op"][0]
    solution = _solution_from_plot(flat, plot, point=0)
    return OperatingPoint(flat=flat, solution=solution, info={"method": "ngspice", "engine": "ngspice"})


def _solution_from_plot(flat: FlatCircuit, plot: RawPlot, *, point: int | slice) -> np.ndarray:
    """MNA unknowns (circuitlab order) from a real ngspice plot; points last -> first axis."""
    rows = []
    for name in flat.nodes:
        rows.append(np.real(plot.vector(_node_vector(name)))[point])
    for flat_element in flat.elements:
        count = flat_element.element.branch_count
        if not count:
            continue
        candidates = _branch_vector(flat_element)
        found = next((c for c in candidates if plot.has(c)), None)
        if found is None:
            raise EngineError(f"ngspice wrote no branch current for {flat_element.path} "
                              f"(looked for {', '.join(candidates)})")
        rows += [np.real(plot.vector(found))[point]] * count
    return np.moveaxis(np.array(rows, dtype=float), 0, -1)


def _signal_vectors(flat: FlatCircuit, names: Sequence[str]) -> tuple[list[str], list[list[str]]]:
    """circuitlab signal keys (``v(node)``, ``i(element)``) and the ngspice names to look for."""
    keys, candidates = [], []
    for name in names:
        text = name.strip()
        lower = text.lower()
        if lower.startswith("i(") and lower.endswith(")"):
            flat_element = flat.element(text[2:-1])
            if not flat_element.element.branch_count:
                raise AnalysisError(f"{flat_element.path} has no branch current "
                                    "(only voltage sources, inductors and controlled voltage sources)")
            keys.append(f"i({flat_element.path.lower()})")
            candidates.append(_branch_vector(flat_element))
            continue
        if lower.startswith("v(") and lower.endswith(")"):
            text = text[2:-1]
        flat.node(text)  # raises TopologyError for an unknown node
        if is_ground(text):
            raise AnalysisError("the ground node is not a signal (it is 0 V by definition)")
        keys.append(f"v({text.lower()})")
        candidates.append([_node_vector(text)])
    return keys, candidates


def _pick(plot: RawPlot, candidates: list[str]) -> np.ndarray:
    for name in candidates:
        if plot.has(name):
            return np.real(plot.vector(name))
    raise EngineError(f"ngspice wrote no vector {candidates[0]!r}")


_WRITABLE_RE = re.compile(r"[vi]\([A-Za-z0-9_][A-Za-z0-9_.]*\)")


def _write_command(raw: str, candidates: list[list[str]]) -> str:
    """``write raw v(a) v(b)``, or ``write raw all`` when a name may not appear in a command."""
    if any(len(c) > 1 for c in candidates):  # branch currents: their ngspice names vary
        return f"write {raw} all"
    if not all(_WRITABLE_RE.fullmatch(c[0]) for c in candidates):  # e.g. a node 'in+'
        return f"write {raw} all"
    return f"write {raw} " + " ".join(c[0] for c in candidates)


def ngspice_dc(
    circuit: Circuit,
    *,
    sweep: str | tuple[str, Any],
    nodes: str | Sequence[str] | None = None,
    node: str | Sequence[str] | None = None,
    timeout: float = DEFAULT_TIMEOUT,
):
    """DC sweep of an independent source or a ``.param`` in ngspice.

    Parameters
    ----------
    circuit
        The circuit (its own analysis cards are ignored).
    sweep
        ``"NAME=start:stop:points[:log]"`` or ``(NAME, values)``; NAME is a
        top-level independent source (its DC value is swept) or a ``.param``.
    nodes
        Node name(s) to return (``"out"``, ``"v(out)"``) or branch currents
        (``"i(V1)"``); default every node voltage (as
        :func:`circuitlab.analysis.dc_sweep.dc_sweep`).
    node
        Older spelling of ``nodes``.
    timeout
        Seconds before the run is stopped.

    Returns
    -------
    circuitlab.analysis.dc_sweep.DcSweepResult
        Signals keyed ``v(node)`` / ``i(element)``.  A linear sweep of a
        source runs ngspice's own ``dc`` command (each point starts from the
        previous solution); logarithmic sweeps, explicit values and
        ``.param`` sweeps run one ``op`` per point (``alter`` or
        ``alterparam`` + ``reset``).  ngspice's ``dc`` command settles each
        point to its default ``reltol`` (1e-3): on diode circuits its values
        can differ from the builtin engine's (converged to 1e-6) by a few
        1e-4 V.
    """
    from circuitlab.analysis.results_time import DcSweepResult

    if nodes is not None and node is not None:
        raise TypeError("give nodes= (or its older spelling node=), not both")
    node = nodes if nodes is not None else node
    name, values, logarithmic = parse_sweep(sweep)
    flat = circuit.flatten()
    names = [node] if isinstance(node, str) else list(node) if node is not None else list(flat.nodes)
    keys, candidates = _signal_vectors(flat, names)
    source = next((e for e in circuit.elements if e.name.lower() == name.lower()
                   and registry.is_source(e)), None)
    if source is None and circuit.param(name) is None:
        raise AnalysisError(f"no independent source or .param named {name!r} to sweep",
                            source=circuit.source)
    signals: dict[str, np.ndarray] = {}
    # evenly spaced source values (to rounding) are one ngspice `dc` command, kept only when the
    # values ngspice swept are ours; anything else is one operating point per value
    linear = source is not None and values.size >= 2 and np.allclose(
        np.diff(values), (values[-1] - values[0]) / (values.size - 1), rtol=1e-9, atol=0)
    if linear and values[-1] != values[0]:
        step = (values[-1] - values[0]) / (values.size - 1)
        control = [f"dc {control_name(source.name, 'the source')} {_number(values[0])} {_number(values[-1])} {_number(step)}",
                   _write_command("{raw:dc}", candidates)]
        plot = run_ngspice(circuit, control, outputs=["dc"], timeout=timeout)["dc"][0]
        swept = np.real(plot.data[0])
        if swept.size == values.size and np.allclose(swept, values, rtol=1e-9,
                                                     atol=1e-12 * np.max(np.abs(values))):
            signals = {key: _pick(plot, c) for key, c in zip(keys, candidates)}
    if not signals:  # one operating point per value
        control = ["set appendwrite"]
        write = _write_command("{raw:dc}", candidates)
        for value in values:
            if source is not None:
                control += [f"alter {control_name(source.name, 'the source')} dc = {_number(value)}",
                            "op", write]
            else:
                control += [f"alterparam {control_name(name, 'the parameter')} = {_number(value)}",
                            "reset", "op", write]
        plots = run_ngspice(circuit, control, outputs=["dc"], timeout=timeout)["dc"]
        if len(plots) != values.size:
            raise EngineError(f"ngspice solved {len(plots)} of the {values.size} sweep points")
        signals = {key: np.array([_pick(p, c)[0] for p in plots]) for key, c in zip(keys, candidates)}
    return DcSweepResult(parameter=name, values=values, signals=signals,
                         metadata={"engine": "ngspice", "log": logarithmic, "title": circuit.title})


def ngspice_tran(
    circuit: Circuit,
    *,
    stop: float,
    step: float,
    nodes: Sequence[str] | None = None,
    start: float = 0.0,
    max_step: float | None = None,
    uic: bool = False,
    method: str | None = None,
    timeout: float = DEFAULT_TIMEOUT,
):
    """Transient analysis ``tran step stop [start [max_step]] [uic]`` in ngspice.

    Parameters
    ----------
    circuit
        The circuit; its ``.ic`` and ``.options`` cards are kept, its
        analysis cards ignored.
    stop, step
        Stop time and output step in seconds (as ngspice, ``step`` also caps
        the internal step unless ``max_step`` is given).
    nodes
        Node names (``"env"``, ``"v(env)"``) or branch currents (``"i(V1)"``); default all nodes.
    start
        Time from which results are kept.
    max_step
        Largest internal step.
    uic
        Skip the initial operating point and start from the ``.ic`` / ``ic=``
        values (ngspice ``uic``).
    method
        Integration method, ``"trap"`` or ``"gear"`` (ngspice ``.options method=``).
    timeout
        Seconds before the run is stopped.

    Returns
    -------
    circuitlab.analysis.tran.TransientResult
        At ngspice's own time points (use ``.resample(step)`` for a uniform grid).
    """
    from circuitlab.analysis.results_time import TransientResult

    if not (stop > 0):
        raise AnalysisError(f"the stop time must be positive (got {stop!r})")
    if not (step > 0):
        raise AnalysisError(f"the time step must be positive (got {step!r})")
    if not (0 <= start < stop):
        raise AnalysisError(f"need 0 <= start < stop (got start={start!r}, stop={stop!r})")
    if max_step is not None and not (max_step > 0):
        raise AnalysisError(f"the maximum step must be positive (got {max_step!r})")
    if method is not None and method.lower() not in ("trap", "gear"):
        raise AnalysisError(f"unknown integration method {method!r} (use 'trap' or 'gear')")
    flat = circuit.flatten()
    keys, candidates = _signal_vectors(flat, list(nodes) if nodes is not None else list(flat.nodes))
    command = f"tran {_number(step)} {_number(stop)}"
    if start or max_step is not None:
        command += f" {_number(start)}"
    if max_step is not None:
        command += f" {_number(max_step)}"
    if uic:
        command += " uic"
    control = [f"option method={method.lower()}"] if method else []
    control += [command, _write_command("{raw:tran}", candidates)]
    plot = run_ngspice(circuit, control, outputs=["tran"], timeout=timeout)["tran"][0]
    time = np.real(plot.vector("time"))
    signals = {key: _pick(plot, c) for key, c in zip(keys, candidates)}
    return TransientResult(time=time, signals=signals,
                           metadata={"engine": "ngspice", "title": circuit.title, "stop": stop,
                                     "step": step, "points": int(time.size)})


def ngspice_noise(
    circuit: Circuit,
    *,
    node: str,
    source: str,
    reference: str | None = None,
    fstart: float = 1.0,
    fstop: float = 1e6,
    points_per_decade: int = 50,
    timeout: float = DEFAULT_TIMEOUT,
):
    """Noise analysis ``noise v(node[,reference]) source dec ...`` in ngspice.

    Parameters
    ----------
    circuit
        The circuit (its own analysis cards are ignored).
    node, reference
        Output node and optional reference node.
    source
        The independent source the noise is referred to (ngspice needs one).
    fstart, fstop, points_per_decade
        The ``dec`` sweep, the grid of :func:`circuitlab.analysis.frequencies.frequency_grid`.
    timeout
        Seconds before the run is stopped.

    Returns
    -------
    circuitlab.analysis.results_noise.NoiseResult
        One source, ``"total"`` (ngspice's ``onoise_spectrum`` squared), and the
        gain's magnitude ``onoise / inoise`` (ngspice gives no phase), so the
        input-referred density is ngspice's ``inoise_spectrum``.
    """
    from circuitlab.analysis.frequencies import frequency_grid
    from circuitlab.analysis.results_noise import NoiseResult

    frequency_grid(fstart, fstop, points_per_decade)  # the builtin grid's checks
    flat = circuit.flatten()
    _check_nodes(flat, [node, reference])
    matches = [f for f in flat.sources if f.path.lower() == source.lower()]
    if not matches:
        raise AnalysisError(f"no independent source named {source!r} to refer the noise to")
    output = _node_vector(node) if reference is None else f"v({node},{reference})"
    control = [
        f"noise {output} {matches[0].path} dec {int(points_per_decade)} {_number(fstart)} {_number(fstop)}",
        "setplot noise1",
        "write {raw:noise} all",
    ]
    plot = run_ngspice(circuit, control, outputs=["noise"], timeout=timeout)["noise"][0]
    frequency = np.real(plot.vector("frequency")).astype(float)
    onoise = np.real(plot.vector("onoise_spectrum")).astype(float)
    inoise = np.real(plot.vector("inoise_spectrum")).astype(float)
    with np.errstate(divide="ignore", invalid="ignore"):
        gain = (onoise / inoise).astype(complex)
    return NoiseResult(frequency=frequency, sources=("total",), elements=("",), contributions=onoise[None] ** 2,
                       gain=gain, node=node, reference=reference, source=matches[0].path,
                       input_unit="A" if registry.letter_of(matches[0].element) == "I" else "V",
                       notes=("ngspice: the total noise only (no per-source split) and the gain's "
                              "magnitude only (no phase)",), metadata={"engine": "ngspice"})
