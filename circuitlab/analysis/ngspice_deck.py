"""The deck circuitlab hands ngspice, and the private place where ngspice runs it.

ngspice runs scripts and commands hidden in a deck's text, so no user text is copied into it:
:func:`write_deck` writes it from the parsed circuit with names that passed
:func:`check_deck_names`, :func:`check_deck` checks the finished text line by line, and
:func:`private_run` gives the folder, environment and command line ngspice runs with.
docs/security.md ("How ngspice is run") states the threats and the guarantees.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from circuitlab.errors import CircuitlabError, EngineError
from circuitlab.netlist import registry
from circuitlab.netlist.circuit import Circuit
from circuitlab.netlist.directives import (
    OPTIONS_SPELLINGS,
    Directive,
    Func,
    Global,
    InitialVoltages,
    Temp,
    directive_cards,
)
from circuitlab.netlist.elements import Origin

__all__ = [
    "DECK_TITLE",
    "DECK_FILE",
    "COMMAND_WORDS",
    "write_deck",
    "check_deck",
    "check_deck_names",
    "control_name",
    "ideal_opamps_for_ngspice",
    "private_run",
    "check_outputs",
    "KEPT_DIRECTIVES",
]

#: The first line of every deck: a fixed title, never a script marker or a card.
DECK_TITLE = "circuitlab deck"
#: The deck's file name inside the private folder.
DECK_FILE = "deck.cir"

#: ngspice 39's command words (``help all``) and control-flow words; a card whose first
#: word is one of them would be a command wherever ngspice reads the deck as a script.
COMMAND_WORDS = frozenset("""
ac alias alter altermod alterparam asciiplot aspice bug cd cdump circbyline codemodel compose
cross dc define deftype delete destroy devhelp diff display disto dump echo edisplay edit eprint
eprvcd esave fft fourier getcwd gnuplot hardcopy help history inventory iplot jobs let linearize
listing load mc_source mdump meas measure mrdump newhelp noise oldhelp op option options plot
print psd pss pz quit rehash remcirc removecirc remzerovec reset reshape resume rspice run rusage
save sens set setcirc setcs setplot setscale setseed settype shell shift show showmod snload
snsave source sp spec state status step stop strcmp sysinfo tf trace tran transpose tutorial
unalias undefine unlet unset version where wrdata write wrs2p
if else end while repeat dowhile foreach break continue label goto
""".split())

# A name written into a card: letters, digits and a few marks ngspice reads as part of a
# name; never a quote, brace, backquote, '$', ';', '\\', '=', ',' or parenthesis.
_NAME_RE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+\-#:/\[\]<>!%@]*\Z")
# A name written into a .control command: letters, digits, '_' and the '.' of a path.
_CONTROL_NAME_RE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.]*\Z")
# A .control line circuitlab writes: no character ngspice's command reader expands.
_CONTROL_LINE_RE = re.compile(r"[A-Za-z0-9_.+\-=(), ]*\Z")
# A number as the circuit cards write it (1k, 2.5e-3, -1) or a bare identifier.
_WORD_RE = re.compile(r"[A-Za-z0-9_.+\-]+\Z")
# The commands circuitlab's .control blocks use (no shell, source, hardcopy, codemodel...).
_CONTROL_COMMANDS = frozenset({"set", "option", "op", "ac", "dc", "tran", "noise", "setplot", "write",
                               "print", "alter", "alterparam", "reset", "quit"})
# Characters no card may hold: they start comments or quotes, or are expanded by ngspice.
_FORBIDDEN = set("`$;\"'\\&|~?")
# The first words a circuit card of the deck may start with, besides element names.
_DOT_CARDS = (".param", ".model", ".subckt", ".ends", ".ic", ".nodeset", *OPTIONS_SPELLINGS,
              ".temp", ".global", ".func")
#: Directives that describe the circuit (rebuilt into the deck) rather than an analysis.
KEPT_DIRECTIVES = (".ic", ".nodeset", *OPTIONS_SPELLINGS, ".temp", ".global", ".func")
# A .func body as the whitelist expression parser reads it: names, numbers, operators, commas.
_FUNC_BODY_RE = re.compile(r"[A-Za-z0-9_.+\-*/^(), ]+\Z")


# ------------------------------------------------------------------ names
def _refuse(what: str, text: str, why: str, origin: Origin | None, element: str | None) -> EngineError:
    origin = origin or Origin()
    return EngineError(f"the ngspice engine refuses {what} {text!r}: {why}",
                       source=origin.source, line=origin.line, element=element)


def _check_name(text: str, what: str, origin: Origin | None, element: str | None) -> None:
    if not _NAME_RE.match(text):
        raise _refuse(what, text, "it holds characters ngspice reads as commands, comments or "
                      "quotes (use letters, digits and _ . + - # : / [ ] < > ! % @)", origin, element)


def _element_names(element: Any) -> Iterable[tuple[str, str]]:
    """(what, name) of every name an element card writes."""
    for node in element.nodes:
        yield "the node name", node
    for attribute in ("control", "model", "subcircuit"):
        value = getattr(element, attribute, None)
        if isinstance(value, str):
            yield f"the {attribute} name", value
    for key, _value in getattr(element, "parameters", ()) or ():
        yield "the parameter name", key
    waveform = getattr(element, "waveform", None)
    for key, _value in waveform.options if waveform is not None else ():
        yield "the waveform option", key


def check_deck_names(circuit: Circuit) -> None:
    """Refuse, in one located line, any name of ``circuit`` that may not reach an ngspice deck.

    Element names may not be an ngspice command word (``hardcopy``, ``codemodel``, ``cd``...),
    and every name (elements, nodes, models, subcircuits, ports, parameters, waveform
    options) must match the deck's name alphabet.

    Parameters
    ----------
    circuit
        The circuit about to be written.

    Raises
    ------
    circuitlab.errors.EngineError
        ``file:line: element: the ngspice engine refuses ...``.
    """
    scopes = [(None, circuit.elements)] + [(s, s.elements) for s in circuit.subcircuits]
    for definition, elements in scopes:
        if definition is not None:
            origin = definition.origin
            where = f".subckt {definition.name}"
            for part in definition.name.split("/"):
                _check_name(part, "the subcircuit name", origin, where)
            for port in definition.ports:
                _check_name(port, "the port name", origin, where)
            for key, _value in (*definition.parameters, *definition.params):
                _check_name(key, "the parameter name", origin, where)
        for element in elements:
            origin = element.origin
            _check_name(element.name, "the element name", origin, element.name)
            if element.name.lower() in COMMAND_WORDS:
                raise _refuse("the element name", element.name, "it is an ngspice command word "
                              "(rename the element)", origin, element.name)
            for what, name in _element_names(element):
                _check_name(name, what, origin, element.name)
            waveform = getattr(element, "waveform", None)
            for _key, value in waveform.options if waveform is not None else ():
                if not _WORD_RE.match(value):  # written verbatim after the parentheses
                    raise _refuse("the waveform option value", value, "it is not a number",
                                  origin, element.name)
    for model in circuit.models:
        where = f".model {model.name}"
        _check_name(model.name, "the model name", model.origin, where)
        if not re.fullmatch(r"[A-Za-z]+", model.type):
            raise _refuse("the model type", model.type, "it is not a device type", model.origin, where)
        for key, _value in model.parameters:
            _check_name(key, "the parameter name", model.origin, where)
    for key, _value in circuit.params:
        _check_name(key, "the parameter name", None, f".param {key}")


def control_name(name: str, what: str = "the name") -> str:
    """``name`` if it may be written into a ``.control`` command, else a one-line :class:`EngineError`.

    Parameters
    ----------
    name
        An element, node or parameter name.
    what
        What it is, for the message.

    Examples
    --------
    >>> control_name("R1")
    'R1'
    >>> control_name("o>x", "the node")  # '>' would redirect circuitlab's own write command
    Traceback (most recent call last):
    circuitlab.errors.EngineError: o>x: the ngspice engine cannot name the node 'o>x' in its commands (use letters, digits, _ and .)
    """
    if not _CONTROL_NAME_RE.match(name):
        raise EngineError(f"the ngspice engine cannot name {what} {name!r} in its commands "
                          "(use letters, digits, _ and .)", element=name)
    return name


# ------------------------------------------------------------------ directives
def _directive_card(card: Directive) -> str:
    """The kept directive ``card`` rebuilt from its checked typed fields, or a one-line refusal."""
    head, origin = card.keyword, card.origin

    def refuse(token: str) -> EngineError:
        return _refuse(f"the {head} token", token, "it is not a name or a number",
                       origin, head)

    if isinstance(card, InitialVoltages):  # v(node)=value pairs
        pairs = [(node, value.text) for node, value in card.voltages]
        for node, value in pairs:
            _check_name(node, "the node name", origin, head)
            if not _WORD_RE.match(value):
                raise refuse(value)
        return f"{head} " + " ".join(f"v({node})={value}" for node, value in pairs)
    if isinstance(card, Func):  # values call it: rebuilt from the checked name, parameters and body
        _check_name(card.name, "the function name", origin, head)
        for parameter in card.parameters:
            _check_name(parameter, "the parameter name", origin, head)
        body = card.body.strip()
        if body.startswith("{") and body.endswith("}"):
            body = body[1:-1].strip()
        if not _FUNC_BODY_RE.match(body):
            raise _refuse("the .func body", card.body, "it is not a plain expression", origin, head)
        return f".func {card.name}({', '.join(card.parameters)}) = {{{body}}}"
    if isinstance(card, Global):
        for node in card.nodes:
            _check_name(node, "the node name", origin, head)
        return " ".join([head, *card.nodes])
    if isinstance(card, Temp):
        values = [value.text for value in card.values]
        for value in values:
            if not _WORD_RE.match(value):
                raise refuse(value)
        return " ".join([head, *values])
    # .options: NAME or NAME=VALUE settings
    words = []
    for key, value in card.settings:
        for token in (key,) if value is None else (key, value):
            if not _WORD_RE.match(token):
                raise refuse(token)
        words.append(key if value is None else f"{key}={value}")
    return " ".join([head, *words])


# ------------------------------------------------------------------ the deck
def ideal_opamps_for_ngspice(circuit: Circuit) -> Circuit:
    """``circuit`` with every op-amp of level ``"ideal"`` naming ``OPAMP_IDEAL`` (itself if none).

    Parameters
    ----------
    circuit
        A circuit whose ideal op-amps may still name another model.
    """
    # ideal_opamp_circuit marks op-amps ideal but keeps their model name (the builtin engine
    # reads the level); ngspice runs the model's text, so the deck names the ideal library model
    # (a gain of 1e9) instead.
    def convert(elements):
        return tuple(replace(e, model="OPAMP_IDEAL", parameters=())
                     if registry.is_opamp(e) and e.level == "ideal" else e for e in elements)

    converted = replace(circuit, elements=convert(circuit.elements),
                        subcircuits=tuple(replace(s, elements=convert(s.elements))
                                          for s in circuit.subcircuits))
    return circuit if converted == circuit else converted


def write_deck(circuit: Circuit, control: Sequence[str]) -> str:
    """The deck ngspice runs: :data:`DECK_TITLE`, the circuit cards, circuitlab's ``.control``, ``.end``.

    Parameters
    ----------
    circuit, control
        The circuit (``PWL(file=...)`` inline; analysis cards and ``.control`` blocks left out, ``.ic``
        ... ``.func`` rebuilt from checked tokens); circuitlab's commands (``set filetype=binary`` ... ``quit``).

    Raises
    ------
    circuitlab.errors.EngineError
        A name or card that may not reach ngspice (one located line).
    """
    check_deck_names(circuit)
    kept = [_directive_card(card) for card in directive_cards(circuit) if card.keyword in KEPT_DIRECTIVES]
    text = replace(circuit, title=DECK_TITLE, directives=()).to_spice().rstrip("\n")
    # library op-amp text carries '*' comment lines: no comment reaches the deck
    lines = [line for line in text.split("\n") if not line.lstrip().startswith("*")]
    if lines and lines[-1].strip().lower() == ".end":
        lines.pop()
    lines[0] = DECK_TITLE
    lines += kept
    lines += [".control", "set filetype=binary", *control, "quit", ".endc", ".end"]
    deck = "\n".join(lines) + "\n"
    check_deck(deck)
    return deck


def check_deck(deck: str) -> None:
    """Check a deck line by line: the shape :func:`write_deck` promises, or an :class:`EngineError`.

    Line 1 is :data:`DECK_TITLE`; every circuit card starts with an element name that is
    no command word or with one of the circuit dot-cards, holds printable ASCII without
    quotes, backquotes, ``$``, ``;`` or ``\\``, and is no comment; exactly one ``.control``
    block follows, whose lines are circuitlab's commands (``set``, ``option``, ``op``,
    ``ac``, ``dc``, ``tran``, ``noise``, ``setplot``, ``write``, ``print``, ``alter``,
    ``alterparam``, ``reset``, ``quit``)
    holding only letters, digits, spaces and ``_.+-=(),``; ``.end`` ends the deck.

    Parameters
    ----------
    deck
        The deck text.
    """
    lines = deck.split("\n")
    if lines and lines[-1] == "":
        lines.pop()

    def bad(number: int, why: str) -> EngineError:
        return EngineError(f"refusing to run ngspice: line {number} of its deck {why}: "
                           f"{lines[number - 1][:80]!r}")

    if not lines or lines[0] != DECK_TITLE:
        raise EngineError("refusing to run ngspice: its deck does not start with its fixed title")
    try:
        start = lines.index(".control")
    except ValueError:
        raise EngineError("refusing to run ngspice: its deck has no .control block") from None
    if lines[start:].count(".control") != 1 or lines[-2:] != [".endc", ".end"]:
        raise EngineError("refusing to run ngspice: its deck must end in one .control block and .end")
    for number, line in enumerate(lines[1:start], start=2):
        if not line.isascii() or not line.isprintable() or _FORBIDDEN & set(line):
            raise bad(number, "holds a character ngspice may expand")
        first = line.split(None, 1)[0].lower() if line.strip() else ""
        if not first or line[0].isspace():
            raise bad(number, "is empty or indented")
        if first.startswith("."):
            if first not in _DOT_CARDS:
                raise bad(number, "is not a circuit card")
        elif not _NAME_RE.match(first) or not first[0].isalpha() or first in COMMAND_WORDS:
            raise bad(number, "does not start with an element name")
    for number, line in enumerate(lines[start + 1:-2], start=start + 2):
        if not _CONTROL_LINE_RE.match(line) or line.split(None, 1)[0].lower() not in _CONTROL_COMMANDS:
            raise bad(number, "is not a plain command")


# ------------------------------------------------------------------ running
def private_run(executable: str, folder: str | Path) -> tuple[list[str], dict[str, str]]:
    """Arguments and ``env`` for :func:`subprocess.run` (``cwd=folder``) running ``folder``'s deck alone.

    Parameters
    ----------
    executable, folder
        The ngspice program; the private temporary folder holding :data:`DECK_FILE`.

    Examples
    --------
    >>> private_run("/usr/bin/ngspice", "/tmp/run")[0]
    ['/usr/bin/ngspice', '-b', '-n', 'deck.cir']
    """
    # -n: no .spiceinit from the working or home folder; no SPICE_*/NGSPICE_* variable of the
    # caller passes (they choose other init scripts and input folders): docs/security.md
    folder = os.fspath(folder)
    environment = {"PATH": os.environ.get("PATH", os.defpath), "HOME": folder, "TMPDIR": folder,
                   "LC_ALL": "C", "LANG": "C"}
    for name in ("LD_LIBRARY_PATH", "DYLD_LIBRARY_PATH", "SYSTEMROOT"):
        if name in os.environ:
            environment[name] = os.environ[name]
    return [executable, "-b", "-n", DECK_FILE], environment


def check_outputs(names: Iterable[str]) -> None:
    """Refuse output names that are not plain words (they become file names in the folder).

    Parameters
    ----------
    names
        The ``{raw:NAME}`` names of a run.

    Examples
    --------
    >>> check_outputs(["ac", "op"])
    >>> check_outputs(["../x"])
    Traceback (most recent call last):
    circuitlab.errors.CircuitlabError: ngspice output names are letters, digits and _ (got '../x')
    """
    for name in names:
        if not re.fullmatch(r"[A-Za-z0-9_]+", name):
            raise CircuitlabError(f"ngspice output names are letters, digits and _ (got {name!r})")
