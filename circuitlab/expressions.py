"""A whitelist parser for SPICE ``.param`` and ``{expression}`` values.

Text is tokenized and parsed by a small recursive-descent parser into an
immutable tree; the tree is evaluated to numbers (``numpy``-vectorized, so
Monte Carlo arrays pass straight through) or converted to ``sympy``.  User
text never reaches ``eval``, ``exec`` or ``sympify``.

Grammar (``^`` and ``**`` are both power, right-associative)::

    expr    := sum
    sum     := product (("+" | "-") product)*
    product := unary (("*" | "/") unary)*
    unary   := ("-" | "+") unary | power
    power   := atom (("^" | "**") unary)?
    atom    := NUMBER | NAME | NAME "(" expr ("," expr)* ")" | "(" expr ")"

Nesting is limited so that hostile or generated text gives a one-line
:class:`~circuitlab.errors.ValueParseError` rather than a ``RecursionError``:
at most :data:`MAX_NESTING` (100) parentheses, signs, powers and function calls
inside one another, and trees at most :data:`MAX_TREE_DEPTH` (250) operators
deep (a chain ``a+b+c+...`` of more than 250 terms is refused).

Examples
--------
>>> round(Expression.parse("1/(2*pi*R1*C1)").evaluate({"R1": 15e3, "C1": 10e-9}), 3)
1061.033
>>> sorted(Expression.parse("{R5/R4 + 1}").names())
['R4', 'R5']
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from circuitlab.data_classes import dataclass
from circuitlab.errors import ValueParseError
from circuitlab.values import try_parse_value

__all__ = ["Expression", "FUNCTIONS", "CONSTANTS", "MAX_NESTING", "MAX_TREE_DEPTH", "MAX_TREE_NODES",
           "UserFunction", "user_functions"]

#: Most parentheses, unary signs, powers and function calls nested in one another.
MAX_NESTING = 100
#: Most levels of the parsed tree (operators applied one on top of another, as in a long sum).
MAX_TREE_DEPTH = 250
#: Most operations in one expression after ``.func`` calls are expanded (bounds the work of nested calls).
MAX_TREE_NODES = 100_000

_TOKEN_RE = re.compile(
    r"""
    (?P<space>\s+)
  | (?P<number>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?[a-zA-Zµμ]*)
  | (?P<name>[A-Za-z_][A-Za-z0-9_.]*)
  | (?P<op>\*\*|[-+*/^(),])
    """,
    re.VERBOSE,
)


def _numpy():
    import numpy

    return numpy


# name -> (arity, numeric implementation factory, sympy implementation factory)
def _np(name: str) -> Callable[..., Any]:
    return lambda *args: getattr(_numpy(), name)(*args)


def _sp(build: Callable[..., Any]) -> Callable[..., Any]:
    return build


def _sympy():
    import sympy

    return sympy


FUNCTIONS: dict[str, tuple[int, Callable[..., Any], Callable[..., Any]]] = {
    "sqrt": (1, _np("sqrt"), lambda x: _sympy().sqrt(x)),
    "exp": (1, _np("exp"), lambda x: _sympy().exp(x)),
    "log": (1, _np("log"), lambda x: _sympy().log(x)),
    "ln": (1, _np("log"), lambda x: _sympy().log(x)),
    "log10": (1, _np("log10"), lambda x: _sympy().log(x, 10)),
    "abs": (1, _np("abs"), lambda x: _sympy().Abs(x)),
    "pow": (2, _np("power"), lambda x, y: x**y),
    "pwr": (2, _np("power"), lambda x, y: x**y),
    "min": (2, _np("minimum"), lambda x, y: _sympy().Min(x, y)),
    "max": (2, _np("maximum"), lambda x, y: _sympy().Max(x, y)),
    "sin": (1, _np("sin"), lambda x: _sympy().sin(x)),
    "cos": (1, _np("cos"), lambda x: _sympy().cos(x)),
    "tan": (1, _np("tan"), lambda x: _sympy().tan(x)),
    "atan": (1, _np("arctan"), lambda x: _sympy().atan(x)),
    "sinh": (1, _np("sinh"), lambda x: _sympy().sinh(x)),
    "cosh": (1, _np("cosh"), lambda x: _sympy().cosh(x)),
    "tanh": (1, _np("tanh"), lambda x: _sympy().tanh(x)),
    # ngspice's step, ramp and limit (behavioural sources use them): u(x) = 1 for x > 0, 0 for x < 0,
    # u(0) = 1/2 as ngspice 39's B sources evaluate it
    "u": (1, lambda x: _numpy().heaviside(x, 0.5), lambda x: _sympy().Heaviside(x, _sympy().S.Half)),
    "uramp": (1, lambda x: _numpy().maximum(x, 0.0), lambda x: _sympy().Max(x, 0)),
    "limit": (3, lambda x, a, b: _numpy().minimum(_numpy().maximum(x, a), b),
              lambda x, a, b: _sympy().Min(_sympy().Max(x, a), b)),
}

CONSTANTS: dict[str, tuple[float, Callable[[], Any]]] = {
    "pi": (math.pi, lambda: _sympy().pi),
}

# Tree nodes are plain tuples: ("num", value), ("name", text), ("neg", node),
# ("bin", op, left, right), ("call", function, (args...)).
Node = tuple


@dataclass(frozen=True)
class UserFunction:
    """A ``.func name(args) = {body}`` definition: parameter names (lower case) and the parsed body."""

    name: str
    parameters: tuple[str, ...]
    body: Expression


def _substitute(tree: Node, bindings: Mapping[str, Node]) -> Node:
    """``tree`` with each ``("name", p)`` of a parameter ``p`` replaced by its argument tree."""
    kind = tree[0]
    if kind == "name":
        return bindings.get(tree[1].lower(), tree)
    if kind == "neg":
        return ("neg", _substitute(tree[1], bindings))
    if kind == "bin":
        return ("bin", tree[1], _substitute(tree[2], bindings), _substitute(tree[3], bindings))
    if kind == "call":
        return ("call", tree[1], tuple(_substitute(arg, bindings) for arg in tree[2]))
    return tree


def _tree_nodes(tree: Node) -> int:
    """Operations in ``tree`` counting shared sub-trees every time they occur (linear time)."""
    sizes: dict[int, int] = {}
    stack = [(tree, False)]
    while stack:
        node, done = stack.pop()
        children = [c for c in (node[2:] if node[0] == "bin" else node[1:2] if node[0] == "neg"
                                else node[2] if node[0] == "call" else ()) if isinstance(c, tuple)]
        if done:
            sizes[id(node)] = 1 + sum(sizes[id(c)] for c in children)
        elif id(node) not in sizes:
            stack.append((node, True))
            stack.extend((c, False) for c in children)
    return sizes[id(tree)]


class _Parser:
    def __init__(self, text: str, functions: Mapping[str, UserFunction] | None = None) -> None:
        self.text = text
        self.functions = functions or {}
        self.tokens: list[tuple[str, str]] = []
        position = 0
        while position < len(text):
            match = _TOKEN_RE.match(text, position)
            if match is None:
                raise ValueParseError(
                    f"unexpected character {text[position]!r} in expression {text!r}"
                )
            kind = match.lastgroup
            if kind != "space":
                self.tokens.append((kind, match.group()))
            position = match.end()
        self.index = 0
        self.depth = 0

    def _quoted(self) -> str:
        return repr(self.text if len(self.text) <= 40 else self.text[:40] + "...")

    def enter(self) -> None:
        """One more level of nesting; refuse more than :data:`MAX_NESTING` (no RecursionError)."""
        self.depth += 1
        if self.depth > MAX_NESTING:
            raise ValueParseError(
                f"expression nested too deeply: more than {MAX_NESTING} levels of parentheses, "
                f"signs, powers or function calls in {self._quoted()}"
            )

    def leave(self) -> None:
        self.depth -= 1

    def peek(self) -> tuple[str, str] | None:
        return self.tokens[self.index] if self.index < len(self.tokens) else None

    def take(self) -> tuple[str, str]:
        token = self.peek()
        if token is None:
            raise ValueParseError(f"expression {self.text!r} ends unexpectedly")
        self.index += 1
        return token

    def expect(self, op: str) -> None:
        token = self.take()
        if token != ("op", op):
            raise ValueParseError(f"expected {op!r} but found {token[1]!r} in expression {self.text!r}")

    def parse(self) -> Node:
        if not self.tokens:
            raise ValueParseError("empty expression")
        node = self.sum()
        if self.peek() is not None:
            raise ValueParseError(f"unexpected {self.peek()[1]!r} in expression {self.text!r}")
        if _tree_depth(node) > MAX_TREE_DEPTH:
            raise ValueParseError(
                f"expression too long: more than {MAX_TREE_DEPTH} operators applied one after "
                f"another in {self._quoted()} (split it into several .param lines)"
            )
        return node

    def sum(self) -> Node:
        node = self.product()
        while self.peek() in (("op", "+"), ("op", "-")):
            op = self.take()[1]
            node = ("bin", op, node, self.product())
        return node

    def product(self) -> Node:
        node = self.unary()
        while self.peek() in (("op", "*"), ("op", "/")):
            op = self.take()[1]
            node = ("bin", op, node, self.unary())
        return node

    def unary(self) -> Node:
        if self.peek() in (("op", "-"), ("op", "+")):
            sign = self.take()[1]
            self.enter()
            operand = self.unary()
            self.leave()
            return ("neg", operand) if sign == "-" else operand
        return self.power()

    def power(self) -> Node:
        base = self.atom()
        if self.peek() in (("op", "^"), ("op", "**")):
            self.take()
            self.enter()
            exponent = self.unary()
            self.leave()
            return ("bin", "^", base, exponent)
        return base

    def user_call(self, function: UserFunction) -> Node:
        """A ``.func`` call: its body with the argument trees in place of the parameters."""
        self.enter()
        args = [self.sum()]
        while self.peek() == ("op", ","):
            self.take()
            args.append(self.sum())
        self.expect(")")
        self.leave()
        if len(args) != len(function.parameters):
            raise ValueParseError(f"{function.name}() takes {len(function.parameters)} argument(s), "
                                  f"got {len(args)} in {self.text!r}")
        tree = _substitute(function.body.tree, dict(zip(function.parameters, args)))
        if _tree_nodes(tree) > MAX_TREE_NODES:
            raise ValueParseError(f"expression too large after expanding .func {function.name}: more "
                                  f"than {MAX_TREE_NODES} operations in {self._quoted()}")
        return tree

    def atom(self) -> Node:
        kind, text = self.take()
        if kind == "number":
            value = try_parse_value(text)
            if value is None:
                raise ValueParseError(f"cannot read number {text!r} in expression {self.text!r}")
            return ("num", value)
        if kind == "name":
            if self.peek() == ("op", "("):
                self.take()
                function = text.lower()
                if function in self.functions:
                    return self.user_call(self.functions[function])
                if function not in FUNCTIONS:
                    allowed = ", ".join(sorted(FUNCTIONS))
                    raise ValueParseError(
                        f"unknown function {text!r} in expression {self.text!r} (allowed: {allowed})"
                    )
                self.enter()
                args = [self.sum()]
                while self.peek() == ("op", ","):
                    self.take()
                    args.append(self.sum())
                self.expect(")")
                self.leave()
                arity = FUNCTIONS[function][0]
                if len(args) != arity:
                    raise ValueParseError(
                        f"{function}() takes {arity} argument(s), got {len(args)} in {self.text!r}"
                    )
                return ("call", function, tuple(args))
            return ("name", text)
        if (kind, text) == ("op", "("):
            self.enter()
            node = self.sum()
            self.expect(")")
            self.leave()
            return node
        raise ValueParseError(f"unexpected {text!r} in expression {self.text!r}")


@dataclass(frozen=True)
class Expression:
    """An immutable parsed expression.

    Attributes
    ----------
    text
        The source text without surrounding braces or quotes.
    tree
        The parsed tree (nested tuples); two expressions are equal when their
        trees are equal.
    """

    text: str
    tree: Node

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Expression) and self.tree == other.tree

    def __hash__(self) -> int:
        return hash(self.tree)

    @classmethod
    def parse(cls, text: str, functions: Mapping[str, UserFunction] | None = None) -> "Expression":
        """Parse ``text``, its braces ``{...}`` and quotes ``'...'`` stripped.

        Calls of ``functions`` (:func:`user_functions`, by lower-case name) are expanded in place.
        """
        stripped = text.strip()
        while len(stripped) >= 2 and (stripped[0], stripped[-1]) in (("{", "}"), ("'", "'"), ('"', '"')):
            stripped = stripped[1:-1].strip()
        return cls(stripped, _Parser(stripped, functions).parse())

    @classmethod
    def constant(cls, value: float) -> "Expression":
        """An expression holding one number."""
        from circuitlab.values import format_spice

        return cls(format_spice(value), ("num", float(value)))

    @property
    def is_constant(self) -> bool:
        """Whether the expression has no free names (it may still contain calls)."""
        return not self.names()

    def names(self) -> frozenset[str]:
        """Free names (parameters) the expression refers to, constants excluded."""
        found: set[str] = set()

        def walk(node: Node) -> None:
            kind = node[0]
            if kind == "name":
                if node[1].lower() not in CONSTANTS:
                    found.add(node[1])
            elif kind == "neg":
                walk(node[1])
            elif kind == "bin":
                walk(node[2])
                walk(node[3])
            elif kind == "call":
                for arg in node[2]:
                    walk(arg)

        walk(self.tree)
        return frozenset(found)

    def evaluate(self, env: Mapping[str, Any] | None = None) -> Any:
        """Evaluate numerically; names are looked up case-insensitively in ``env``.

        Values in ``env`` may be numpy arrays (they broadcast).

        Raises
        ------
        circuitlab.errors.ValueParseError
            For an unknown name, a division by zero, and a result that is not a
            finite real number: an overflow (``10^400``), a complex value
            (``(-2)^0.5``) or NaN (``sqrt(-1)``).  The caller adds the location.
        """
        tree = self.tree
        if tree[0] == "num" and math.isfinite(tree[1]):  # a plain number: no numpy state, no walk
            return tree[1]
        numpy = _numpy()
        try:
            with numpy.errstate(all="ignore"):  # non-finite results are refused below, in one line
                result = self._run(env)
        except OverflowError:
            raise ValueParseError(f"overflow in expression {{{self.text}}}: a value beyond "
                                  "the floating-point range (about 1.8e308)") from None
        except ZeroDivisionError:
            raise ValueParseError(f"division by zero in expression {{{self.text}}}") from None
        return _finite_real(result, self.text)

    def _run(self, env: Mapping[str, Any] | None) -> Any:
        lookup = _CaseInsensitive(env or {})

        def run(node: Node) -> Any:
            kind = node[0]
            if kind == "num":
                return node[1]
            if kind == "name":
                key = node[1].lower()
                if key in lookup:
                    return lookup[key]
                if key in CONSTANTS:
                    return CONSTANTS[key][0]
                raise ValueParseError(f"unknown parameter {node[1]!r} in expression {{{self.text}}}")
            if kind == "neg":
                return -run(node[1])
            if kind == "bin":
                left, right = run(node[2]), run(node[3])
                op = node[1]
                if op == "+":
                    return left + right
                if op == "-":
                    return left - right
                if op == "*":
                    return left * right
                if op == "/":
                    if _is_zero(right):
                        raise ValueParseError(f"division by zero in expression {{{self.text}}}")
                    return left / right
                return left**right
            function = FUNCTIONS[node[1]][1]
            return function(*(run(arg) for arg in node[2]))

        return run(self.tree)

    def to_sympy(self, symbols: Mapping[str, Any] | None = None) -> Any:
        """Convert to a sympy expression; names map through ``symbols`` (case-insensitive).

        Names missing from ``symbols`` become ``sympy.Symbol(name)``; numbers
        become exact rationals when they are short decimals (``0.5`` -> 1/2).
        """
        sympy = _sympy()
        lookup = {key.lower(): value for key, value in (symbols or {}).items()}

        def run(node: Node) -> Any:
            kind = node[0]
            if kind == "num":
                return sympy.nsimplify(node[1], rational=True) if _short(node[1]) else sympy.Float(node[1])
            if kind == "name":
                key = node[1].lower()
                if key in lookup:
                    return lookup[key]
                if key in CONSTANTS:
                    return CONSTANTS[key][1]()
                return sympy.Symbol(node[1])
            if kind == "neg":
                return -run(node[1])
            if kind == "bin":
                left, right = run(node[2]), run(node[3])
                return {"+": lambda: left + right, "-": lambda: left - right,
                        "*": lambda: left * right, "/": lambda: left / right,
                        "^": lambda: left**right}[node[1]]()
            return FUNCTIONS[node[1]][2](*(run(arg) for arg in node[2]))

        return run(self.tree)

    def __str__(self) -> str:
        return self.text


class _CaseInsensitive:
    """Case-insensitive lookups in a mapping, copied only when a key is not in lower case.

    The environments of a flattened netlist hold every ``.param`` under lower-case keys,
    so copying one per evaluation would make a netlist of n cards cost n^2.  (Of two keys
    differing only in case, the lower-case one is found first.)
    """

    def __init__(self, env: Mapping[str, Any]) -> None:
        self.env = env
        self.lowered: dict[str, Any] | None = None

    def _copy(self) -> dict[str, Any]:
        if self.lowered is None:
            self.lowered = {key.lower(): value for key, value in self.env.items()}
        return self.lowered

    def __contains__(self, key: str) -> bool:
        return key in self.env or key in self._copy()

    def __getitem__(self, key: str) -> Any:
        return self.env[key] if key in self.env else self._copy()[key]


def _tree_depth(tree: Node) -> int:
    """Levels of ``tree``, counted without recursion (the tree may be deep)."""
    deepest = 0
    pending = [(tree, 1)]
    while pending:
        node, level = pending.pop()
        deepest = max(deepest, level)
        kind = node[0]
        if kind == "neg":
            pending.append((node[1], level + 1))
        elif kind == "bin":
            pending += [(node[2], level + 1), (node[3], level + 1)]
        elif kind == "call":
            pending += [(arg, level + 1) for arg in node[2]]
    return deepest


def _finite_real(value: Any, text: str) -> Any:
    """``value`` when it is real and finite (every entry of an array), else a ValueParseError."""
    if type(value) is float and math.isfinite(value):  # the common scalar result, checked cheaply
        return value
    numpy = _numpy()
    if isinstance(value, complex) or numpy.iscomplexobj(value):
        raise ValueParseError(f"expression {{{text}}} has a complex value (a negative number to a "
                              "fractional power?): circuit values must be real")
    try:
        finite = bool(numpy.all(numpy.isfinite(value)))
    except TypeError:  # not a number at all (a sympy value passed in env): left to the caller
        return value
    if not finite:
        if bool(numpy.any(numpy.isnan(value))):
            raise ValueParseError(f"expression {{{text}}} is not a number (NaN: the square root or "
                                  "logarithm of a negative number, or inf - inf?)")
        raise ValueParseError(f"overflow in expression {{{text}}}: the value is infinite (beyond "
                              "the floating-point range of about 1.8e308, or a logarithm of 0)")
    return value


def _is_zero(value: Any) -> bool:
    try:
        return bool(value == 0)
    except ValueError:  # arrays: only refuse when every entry is zero
        return bool((value == 0).all())


def _short(value: float) -> bool:
    text = repr(value)
    return "e" not in text and len(text.replace("-", "").replace(".", "")) <= 12


_CALL_RE = re.compile(r"([A-Za-z_][A-Za-z0-9_.]*)\s*\(")


def user_functions(definitions: Sequence[tuple[str, Sequence[str], str]]) -> dict[str, UserFunction]:
    """Parse ``.func`` definitions ``(name, parameters, body text)`` into :class:`UserFunction` s.

    A body may call built-in functions and other ``.func`` functions defined
    before or after it; a function that calls itself, directly or through
    others, is refused (SPICE expressions have no conditionals, so recursion
    never ends), as is a name that is a built-in function.

    Parameters
    ----------
    definitions
        ``(name, parameter names, body text)`` of each ``.func``, in any order.

    Returns
    -------
    dict
        Lower-case name -> :class:`UserFunction`.

    Raises
    ------
    circuitlab.errors.ValueParseError
        Naming the function, for a recursion, a duplicate or built-in name, a
        repeated parameter or a body that does not parse.

    Examples
    --------
    >>> found = user_functions([("half", ["x"], "x/2"), ("par", ["a", "b"], "a*b/(a+b)")])
    >>> Expression.parse("{par(half(4k), 2k)}", found).evaluate()
    1000.0
    """
    texts: dict[str, tuple[str, tuple[str, ...], str]] = {}
    for name, parameters, body in definitions:
        key = name.lower()
        if key in FUNCTIONS:
            raise ValueParseError(f".func {name}: {name!r} is a built-in function")
        if key in texts:
            raise ValueParseError(f".func {name}: defined twice")
        lowered = tuple(p.lower() for p in parameters)
        if len(set(lowered)) != len(lowered):
            raise ValueParseError(f".func {name}: a parameter name is repeated")
        texts[key] = (name, lowered, body)
    calls = {key: [c.lower() for c in _CALL_RE.findall(body) if c.lower() in texts]
             for key, (_, _, body) in texts.items()}
    done: dict[str, UserFunction] = {}
    for root in texts:  # depth-first, with an explicit stack: callees are parsed before callers
        path: list[str] = []
        stack = [(root, False)]
        while stack:
            key, leaving = stack.pop()
            if leaving:
                path.pop()
                name, parameters, body = texts[key]
                try:
                    done[key] = UserFunction(name, parameters, Expression.parse(body, done))
                except ValueParseError as error:
                    raise ValueParseError(f".func {name}: {error.message}") from None
                continue
            if key in done:
                continue
            if key in path:
                cycle = " -> ".join(texts[k][0] for k in path[path.index(key):] + [key])
                raise ValueParseError(f".func {texts[key][0]}: recursive definition refused ({cycle})")
            path.append(key)
            stack.append((key, True))
            stack.extend((callee, False) for callee in reversed(calls[key]))
    return done
