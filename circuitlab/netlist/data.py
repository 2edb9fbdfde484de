"""The plain data of a netlist: ``.model`` cards, ``.subckt`` definitions and what the reader found.

The bottom of the netlist modules (docs/architecture.md, "The netlist modules"): the reader
(:mod:`circuitlab.netlist.spice`) produces a :class:`ParsedNetlist` of these, which
:class:`circuitlab.netlist.circuit.Circuit` assembles; the node, symbol-name and data-file
helpers here are shared by the reader, the flattener and the analyses.
"""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import field
from pathlib import Path
from typing import Any

from circuitlab.data_classes import dataclass
from circuitlab.errors import CircuitlabError, NetlistError
from circuitlab.expressions import Expression
from circuitlab.netlist.elements import Element, Origin

__all__ = [
    "Model",
    "SubcircuitDefinition",
    "ParsedNetlist",
    "is_ground",
    "symbol_name",
    "resolve_data_file",
    "shows_text",
    "without_foreign_text",
    "collection_paused",
]

GROUND_NAMES = frozenset({"0", "gnd"})
#: Names of files whose text may appear in messages (besides the netlist read itself).
NETLIST_SUFFIXES = frozenset({".cir", ".ckt", ".net", ".sp", ".spi", ".spice", ".inc", ".lib",
                              ".mod", ".model", ".sub", ".subckt", ".cmp", ".mdl"})


def shows_text(source: str | None, main: str | None) -> bool:
    """Whether messages may quote text from ``source``: the netlist itself, text that is not a
    file (``<string>``) and files named like netlists (:data:`NETLIST_SUFFIXES`), but no other
    file (``/etc/shadow`` reached through ``.include``; see :func:`without_foreign_text`).

    Parameters
    ----------
    source
        The file an error is located in.
    main
        The netlist that was read (a file the user named, or ``"<string>"``-like text).

    Examples
    --------
    >>> shows_text("lib/opamps.lib", "slip.cir"), shows_text("/etc/shadow", "slip.cir")
    (True, False)
    """
    if source is None or source == main or source.startswith("<"):
        return True
    return Path(source).suffix.lower() in NETLIST_SUFFIXES


def without_foreign_text(error: CircuitlabError, main: str | None) -> CircuitlabError:
    """``error``, or when it is located in a file that is not named like a netlist, the same
    error naming only that file and line.

    An ``.include`` can name any file (``/etc/shadow``); the text of such a file
    must not be echoed in a message (a card's text, an element name, an
    expression), so the message then says where, but not what.

    Parameters
    ----------
    error
        An error raised while reading or flattening the netlist ``main``.
    main
        The netlist that was read.

    Examples
    --------
    >>> from circuitlab.errors import NetlistError
    >>> error = NetlistError("unknown card 'root:x:0:0'", source="/etc/passwd", line=1)
    >>> without_foreign_text(error, "slip.cir").message.startswith("this line is refused")
    True
    """
    if shows_text(error.source, main):
        return error
    return type(error)("this line is refused; the file is not named like a netlist (.cir, .sp, .inc, "
                       ".lib, ...), so its text is not shown", source=error.source, line=error.line)


def is_ground(node: str) -> bool:
    """Whether ``node`` is the ground node (``0`` or its alias ``gnd``).

    Parameters
    ----------
    node
        Node name as written in the netlist (case-insensitive).

    Examples
    --------
    >>> is_ground("0"), is_ground("GND"), is_ground("n1")
    (True, True, False)
    """
    # called for every node of every element: lower-case only what could be "gnd"
    return node in GROUND_NAMES or (len(node) <= 3 and node.lower() in GROUND_NAMES)


def symbol_name(path: str) -> str:
    """The sympy symbol name of an element path, a Python identifier: ``X1.R2`` -> ``X1_R2``.

    Dots (and any other character that cannot appear in a Python identifier)
    become ``_``; a name that is a Python keyword (an inductor called
    ``lambda``) gets a trailing ``_``.  Both sympy routes (the symbolic MNA of
    :mod:`circuitlab.symbolic` and sympy-domain values of
    :meth:`FlatCircuit`) name their symbols with it.

    Parameters
    ----------
    path
        Element path after flattening (designators joined by ``.``).

    Returns
    -------
    str

    Examples
    --------
    >>> symbol_name("X1.R2"), symbol_name("R-1"), symbol_name("lambda")
    ('X1_R2', 'R_1', 'lambda_')
    """
    import keyword
    import re

    name = re.sub(r"[^0-9A-Za-z_]", "_", path)
    return name + "_" if keyword.iskeyword(name) else name


@dataclass(frozen=True)
class Model:
    """A ``.model NAME TYPE(param=value ...)`` card."""

    name: str
    type: str
    parameters: tuple[tuple[str, Expression], ...] = ()
    origin: Origin | None = field(default=None, compare=False, repr=False)

    def parameter_values(self, env: Mapping[str, Any] | None = None) -> dict[str, float]:
        """Parameters as numbers, keys upper case."""
        return {name.upper(): float(value.evaluate(env)) for name, value in self.parameters}


@dataclass(frozen=True)
class SubcircuitDefinition:
    """A ``.subckt NAME ports... [params: k=v ...]`` ... ``.ends`` block.

    A ``.subckt inner`` defined inside ``.subckt outer`` is known only there, as
    in ngspice: it is kept as its own definition named ``outer/inner`` (the
    outer body's ``X`` cards name it so), and written at the top level.
    """

    name: str
    ports: tuple[str, ...]
    parameters: tuple[tuple[str, Expression], ...] = ()
    elements: tuple[Element, ...] = ()
    params: tuple[tuple[str, Expression], ...] = ()  # .param cards inside the body
    origin: Origin | None = field(default=None, compare=False, repr=False)
    #: ``(name, Origin)`` of the body's ``.param`` cards, so that their errors are located
    param_origins: tuple[tuple[str, Origin], ...] = field(default=(), compare=False, repr=False)


@dataclass(frozen=True)
class ParsedNetlist:
    """What :func:`circuitlab.netlist.spice.read_netlist` found in a netlist: the fields of a
    :class:`~circuitlab.netlist.circuit.Circuit` (see there), which ``Circuit.from_spice`` assembles."""

    title: str
    elements: Sequence[Element]  # an ElementTable (circuitlab.netlist.table)
    subcircuits: tuple[SubcircuitDefinition, ...]
    params: tuple[tuple[str, Expression], ...]
    param_origins: tuple[tuple[str, Origin], ...]
    models: tuple[Model, ...]
    directives: tuple[str, ...]
    directive_origins: tuple[tuple[str, Origin], ...]
    cards: tuple[Any, ...]
    source: str
    input_files: tuple[Path, ...]
    data_roots: tuple[Path, ...] | None
    data_roots_hint: str


def _location(origin: Origin | None) -> dict[str, Any]:
    if origin is None:
        return {}
    return {"source": origin.source, "line": origin.line}


def resolve_data_file(name: str, base_directory: str | Path | None,
                      roots: Sequence[Path] | None = None, outside_hint: str = "") -> Path:
    """The path a ``PWL(file=name)`` reads, as every engine finds it.

    A relative name is looked up next to the netlist (``base_directory``)
    first, then in the working folder.  With ``roots`` (a design's folder and
    the shared ``lib/`` beside it) a relative name is only looked up next to the
    netlist, and the resolved path (symlinks followed) must lie inside a root.

    Parameters
    ----------
    name
        The file name as written in the netlist.
    base_directory
        The netlist's folder, or None for netlist text.
    roots
        Folders the file must resolve inside, or None (anywhere).
    outside_hint
        Appended to the refusal (how the user opts out).

    Raises
    ------
    NetlistError
        When ``roots`` are given and the file resolves outside all of them
        (without location: the caller names the element).

    Examples
    --------
    >>> resolve_data_file("wave.csv", "/designs/slip").as_posix()  # next to the netlist
    '/designs/slip/wave.csv'
    """
    path = Path(name)
    if not path.is_absolute() and base_directory is not None:
        candidate = Path(base_directory) / path
        if roots is not None or candidate.exists() or not path.exists():
            path = candidate
    if roots is None:
        return path
    resolved = path.resolve()
    if not any(resolved.is_relative_to(root) for root in roots):
        folders = " or ".join(str(root) for root in roots)
        raise NetlistError(f"PWL(file={name!r}) resolves outside the folders this netlist may read "
                           f"({folders}){outside_hint}")
    return resolved


#: objects made with the collector paused from which they are moved to the oldest generation
#: unscanned (a 20,000-section ladder makes about 160,000; a small netlist a few hundred)
_MANY_OBJECTS = 20_000


@contextlib.contextmanager
def collection_paused() -> Iterator[None]:
    """Cyclic garbage collection off while a large netlist is read or flattened.

    Such a netlist allocates hundreds of thousands of acyclic objects, and the collector's passes
    over them cost about 25 % of the time.  When many were made, they are then moved to the
    oldest generation unscanned (``gc.freeze`` and ``gc.unfreeze``: the documented "move to
    the permanent generation" and "back into the oldest generation"), so the next young
    collections do not walk them twice more (about 100 ms for that ladder); only when nothing
    else is frozen, so a program's own ``gc.freeze`` stands.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            if gc.get_count()[0] > _MANY_OBJECTS and gc.get_freeze_count() == 0:
                gc.freeze()
                gc.unfreeze()
            gc.enable()

