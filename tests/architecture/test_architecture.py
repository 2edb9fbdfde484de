"""Imports between the packages of circuitlab go one way (README, "Architecture", docs/architecture.md).

Every ``import`` of a ``circuitlab`` module — at module level or deferred inside a
function — is read from the source with :mod:`ast` and checked against the layer map
below: a package may import only packages of a strictly lower layer (or, for the listed
same-layer pairs, the one named).  A new upward import fails here with the file and line.
The same walk checks that element kinds are asked of the registry
(:mod:`circuitlab.netlist.registry`) rather than tested by class or letter, that no
modules of one package import each other in a circle, and that no private name
(``_x``) is imported from another package; each known exception names its reason.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "circuitlab"

#: Layer of each top-level module or package of circuitlab (0 is the foundation).
LAYERS = {
    "errors": 0,
    "data_classes": 0,  # the package's dataclass decorator (standard library only)
    "values": 1,
    "budgets": 1,
    "tolerance_text": 1,
    "constants": 1,
    "halfpower": 1,
    "expressions": 2,
    "io": 2,
    "parallel": 2,  # where tasks run: serial, concurrent.futures, dask (errors only below it)
    "figures": 3,
    "models": 3,
    "devices": 3.5,  # nonlinear device equations (diode, op-amp stages, transistors): models below
    "netlist": 4,
    "analysis": 5,
    "symbolic": 6,  # a numeric tf of a nonlinear circuit linearizes at analysis' operating point
    "tolerance": 7,
    "sensors": 6,
    "dsp": 6,
    "design": 6,
    "explore": 7.5,  # the design search runs the tolerance machinery; report draws on explore
    "checks": 7,
    "report": 8,
    "grasp": 7,  # the slip-prevention simulation: sensors (eq. 2.17) below it
    "cli": 9,
    "__init__": 9,
    "__main__": 10,
}


def _imports() -> list[tuple[str, str, Path, int]]:
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        source = path.relative_to(PACKAGE).parts[0].removesuffix(".py")
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                modules = [node.module]
                if node.module == "circuitlab":  # from circuitlab import figures, __version__
                    modules = [f"circuitlab.{alias.name}" for alias in node.names
                               if alias.name in LAYERS]
            elif isinstance(node, ast.Import):
                modules = [alias.name for alias in node.names]
            else:
                continue
            for module in modules:
                parts = module.split(".")
                if parts[0] == "circuitlab" and len(parts) > 1 and parts[1] != source:
                    found.append((source, parts[1], path, node.lineno))
    return found


def test_every_package_has_a_layer() -> None:
    names = {p.name.removesuffix(".py") for p in PACKAGE.iterdir()
             if (p.suffix == ".py" or (p / "__init__.py").exists())}
    # circuitlab/devices (layer 3.5) may not exist yet in a tree without the device package
    assert names == set(LAYERS) - ({"devices"} - names)


def test_no_relative_imports_hide_from_the_check() -> None:
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.level:
                pytest.fail(f"{path}:{node.lineno}: relative import")


def test_imports_go_down_the_layers() -> None:
    imports = _imports()
    assert len(imports) > 100  # the walk does see the imports
    upward = [f"{path.relative_to(PACKAGE.parent)}:{line}: {source} imports {target}"
              for source, target, path, line in imports
              if LAYERS[target] >= LAYERS[source]]
    assert not upward, "\n".join(upward)


# ----------------------------------------------------------------- element registry
#: where element kinds are declared and listed: dispatch on an element's class is their business
REGISTRY_MODULES = ("netlist/registry.py", "netlist/elements/")

#: modules still testing an element's class or letter, with the reason each is allowed for now
KIND_DISPATCH_EXCEPTIONS: dict[str, str] = {}


def _element_class_names() -> set[str]:
    from circuitlab.netlist.elements import Element
    from circuitlab.netlist.registry import KINDS

    names = set()
    for kind in KINDS:
        names.update(c.__name__ for c in kind.__mro__ if issubclass(c, Element) and c is not Element)
    return names


def _kind_dispatch(tree: ast.AST, classes: set[str]) -> list[tuple[int, str]]:
    """``isinstance(x, <element class>)`` and comparisons of an ``.letter`` in ``tree``."""
    found = []
    for node in ast.walk(tree):
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                and node.func.id in ("isinstance", "issubclass") and len(node.args) == 2):
            named = {n.id for n in ast.walk(node.args[1]) if isinstance(n, ast.Name)}
            named |= {n.attr for n in ast.walk(node.args[1]) if isinstance(n, ast.Attribute)}
            if named & classes:
                found.append((node.lineno, f"{node.func.id}(..., {', '.join(sorted(named & classes))})"))
        elif isinstance(node, ast.Compare):
            if any(isinstance(side, ast.Attribute) and side.attr == "letter"
                   for side in [node.left, *node.comparators]):
                found.append((node.lineno, "a comparison of .letter"))
    return found


def test_element_kinds_are_asked_of_the_registry() -> None:
    classes = _element_class_names()
    assert {"Resistor", "Diode", "OpAmp", "SubcircuitInstance"} <= classes
    offending, seen = [], set()
    for path in sorted(PACKAGE.rglob("*.py")):
        relative = path.relative_to(PACKAGE).as_posix()
        if relative.startswith(REGISTRY_MODULES):
            continue
        found = _kind_dispatch(ast.parse(path.read_text(encoding="utf-8")), classes)
        if found:
            seen.add(relative)
        if found and relative not in KIND_DISPATCH_EXCEPTIONS:
            offending += [f"circuitlab/{relative}:{line}: {what}" for line, what in found]
    stale = sorted(set(KIND_DISPATCH_EXCEPTIONS) - seen)
    assert not stale, f"no dispatch left in {stale}: delete them from KIND_DISPATCH_EXCEPTIONS"
    assert not offending, "element kind tested outside the registry (ask circuitlab.netlist.registry):\n" + \
        "\n".join(offending)


def test_the_dispatch_scan_sees_dispatch() -> None:
    source = "isinstance(e, OpAmp)\nif e.letter in 'RC': pass\nisinstance(e, (int, str))\n"
    assert [what for _, what in _kind_dispatch(ast.parse(source), _element_class_names())] == [
        "isinstance(..., OpAmp)", "a comparison of .letter"]


# ----------------------------------------------------------------- cycles and private names
#: import cycles between modules of one package (counting deferred imports), each named with why
KNOWN_CYCLES: dict[frozenset[str], str] = {}

#: private names imported from another package: (importing module, imported module, name) -> why
KNOWN_PRIVATE_IMPORTS: dict[tuple[str, str, str], str] = {}


def _module_names() -> dict[str, Path]:
    modules = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        modules[".".join(parts)] = path
    return modules


def _module_graph() -> dict[str, set[str]]:
    """Module -> the circuitlab modules it imports (module level or deferred)."""
    modules = _module_names()

    def resolve(name: str) -> str | None:
        while name and name not in modules:
            name = name.rpartition(".")[0]
        return name or None

    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            targets = []
            if isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith("circuitlab."):
                inner = node.module.removeprefix("circuitlab.")
                targets = [f"{inner}.{a.name}" if f"{inner}.{a.name}" in modules else inner for a in node.names]
            elif isinstance(node, ast.Import):
                targets = [a.name.removeprefix("circuitlab.") for a in node.names if a.name.startswith("circuitlab.")]
            graph[name].update(t for t in map(resolve, targets) if t and t != name)
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[frozenset[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = set()
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.add(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(frozenset(component))
    return found


def test_no_import_cycles_inside_a_package() -> None:
    graph = _module_graph()
    assert "netlist.registry" in graph["netlist.spice"]  # the walk sees `from circuitlab.netlist import registry`
    assert frozenset({"a", "b"}) in _cycles({"a": {"b"}, "b": {"a"}, "c": {"a"}})
    new = [" -> ".join(sorted(cycle)) for cycle in _cycles(graph) if cycle not in KNOWN_CYCLES]
    assert not new, "import cycles between modules of one package:\n" + "\n".join(new)
    gone = [" -> ".join(sorted(cycle)) for cycle in KNOWN_CYCLES if cycle not in _cycles(graph)]
    assert not gone, "a known cycle is gone: delete it from KNOWN_CYCLES:\n" + "\n".join(gone)


#: the netlist modules from the bottom up (docs/architecture.md, "The netlist modules"): each imports
#: only modules before it, so the reader and the flattener never import the Circuit they serve
NETLIST_ORDER = ("netlist.elements", "netlist.registry", "netlist.directives", "netlist.data",
                 "netlist.evaluation", "netlist.table", "netlist.flat", "netlist.flatten", "netlist.spice", "netlist.circuit")


def _netlist_rank(module: str) -> int | None:
    return next((rank for rank, name in enumerate(NETLIST_ORDER)
                 if module == name or module.startswith(name + ".")), None)


def test_the_netlist_modules_go_one_way() -> None:
    graph = _module_graph()
    netlist = [name for name in graph if name.startswith("netlist.")]
    assert {_netlist_rank(name) for name in netlist} == set(range(len(NETLIST_ORDER)))  # all placed
    upward = [f"{name} imports {target}" for name in netlist for target in sorted(graph[name])
              if target.startswith("netlist.") and _netlist_rank(target) > _netlist_rank(name)]
    assert not upward, "netlist modules importing a later one (NETLIST_ORDER):\n" + "\n".join(upward)
    assert _netlist_rank("netlist.circuit") > _netlist_rank("netlist.spice")  # the check can fail


def test_the_reader_and_flattener_load_without_the_circuit() -> None:
    """At run time too: importing the reader, writer and flattener loads no ``netlist.circuit``."""
    code = ("import sys, circuitlab.netlist.spice, circuitlab.netlist.flatten, circuitlab.netlist.evaluation\n"
            "print(sorted(m for m in sys.modules if m.startswith('circuitlab.netlist.')))")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                            cwd=PACKAGE.parent).stdout
    assert "circuitlab.netlist.spice" in loaded and "circuitlab.netlist.flat'" in loaded
    assert "circuitlab.netlist.circuit" not in loaded


def test_no_private_names_imported_across_packages() -> None:
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        relative = path.relative_to(PACKAGE).as_posix()
        package = relative.split("/")[0].removesuffix(".py")
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not (isinstance(node, ast.ImportFrom) and node.level == 0
                    and (node.module or "").startswith("circuitlab.")):
                continue
            if node.module.split(".")[1] == package:
                continue
            for alias in node.names:
                if (alias.name.startswith("_") and not alias.name.startswith("__")
                        and (relative, node.module, alias.name) not in KNOWN_PRIVATE_IMPORTS):
                    found.append(f"circuitlab/{relative}:{node.lineno}: {alias.name} from {node.module}")
    assert not found, "private names imported from another package:\n" + "\n".join(found)


def test_docs_list_the_layers_of_the_test() -> None:
    """docs/architecture.md's layer table is LAYERS (the README and package docstring follow it)."""
    import re

    text = (PACKAGE.parent / "docs" / "architecture.md").read_text(encoding="utf-8")
    documented = {}
    for layer, packages in re.findall(r"^\|\s*([0-9.]+)\s*\|\s*(.+?)\s*\|$", text, re.MULTILINE):
        for name in re.findall(r"`([a-z_]+)`", packages):
            documented[name] = float(layer)
    assert documented == {name: float(layer) for name, layer in LAYERS.items()}


def test_dataclasses_are_made_by_the_package_decorator() -> None:
    """docs/architecture.md, "The package's dataclass decorator": no module compiles its own."""
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.name == "data_classes.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module == "dataclasses" and \
                    any(alias.name == "dataclass" for alias in node.names):
                found.append(f"circuitlab/{path.relative_to(PACKAGE)}:{node.lineno}")
            if isinstance(node, ast.Attribute) and node.attr == "dataclass" and \
                    isinstance(node.value, ast.Name) and node.value.id == "dataclasses":
                found.append(f"circuitlab/{path.relative_to(PACKAGE)}:{node.lineno}")
    assert not found, "use circuitlab.data_classes.dataclass:\n" + "\n".join(found)
