"""Element-value evaluation: netlist expressions and ``.param`` cards as numbers or sympy.

The flattener (:mod:`circuitlab.netlist.flatten`) evaluates every element value with a
:class:`ValueEvaluator`; the nonlinear engine and the Monte Carlo sampler evaluate a
circuit's ``.param`` cards with the same one, so a value means the same everywhere.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from circuitlab.errors import ValueParseError
from circuitlab.expressions import Expression
from circuitlab.netlist.data import _location

__all__ = ["DOMAINS", "ValueEvaluator"]

#: the domains values are evaluated in: floats or numpy arrays (a Monte Carlo batch), or sympy
DOMAINS = ("numeric", "sympy")


class ValueEvaluator:
    """Evaluates netlist expressions in one domain; ``.param`` cards in dependency order.

    Parameters
    ----------
    domain
        ``"numeric"`` (floats, or numpy arrays for a batch) or ``"sympy"``.

    Raises
    ------
    ValueError
        For another domain.

    Examples
    --------
    >>> from circuitlab.expressions import Expression
    >>> evaluator = ValueEvaluator("numeric")
    >>> evaluator(Expression.parse("{2*r}"), {"r": 1e3})
    2000.0
    >>> evaluator.resolve((("gain", Expression.parse("{r/1k}")), ("r", Expression.parse("2k"))), {}, {}, "")
    {'r': 2000.0, 'gain': 2.0}
    """

    def __init__(self, domain: str) -> None:
        if domain not in DOMAINS:
            raise ValueError(f"unknown domain {domain!r} (use 'numeric' or 'sympy')")
        self.domain = domain

    def __call__(self, expression: Expression, env: Mapping[str, Any]) -> Any:
        """``expression`` evaluated with the names of ``env`` (lower case) in this domain."""
        if self.domain == "numeric":
            return expression.evaluate(env)
        return expression.to_sympy(env)

    def resolve(
        self,
        assignments: tuple[tuple[str, Expression], ...],
        outer: Mapping[str, Any],
        substitutions: Mapping[str, Any],
        where: str,
        origins: Mapping[str, Any] | None = None,
    ) -> dict[str, Any]:
        """``outer`` with the ``.param`` ``assignments`` evaluated in dependency order.

        The walk keeps its own stack, so a chain of thousands of cards in any order does not
        hit Python's recursion limit.

        Parameters
        ----------
        assignments
            ``(name, expression)`` of the ``.param`` cards of one scope.
        outer
            The names already known (an enclosing scope), lower case.
        substitutions
            Values that replace cards by lower-case name (a sweep or a Monte Carlo batch).
        where
            The element a circular definition is reported at (``""``: none).
        origins
            Lower-case name to the :class:`~circuitlab.netlist.elements.Origin` of its card,
            so that an error evaluating it names its file and line.

        Returns
        -------
        dict
            The names of ``outer`` and of the cards (lower case) with their values.

        Raises
        ------
        circuitlab.errors.ValueParseError
            For circular definitions or an expression that cannot be evaluated, at its card.
        """
        pending = {name.lower(): (name, expr) for name, expr in assignments}
        env = dict(outer)
        done: dict[str, Any] = {}

        def dependencies(key: str) -> list[str]:
            return [name.lower() for name in pending[key][1].names() if name.lower() in pending]

        for root in pending:
            path = [root]
            while path:
                key = path[-1]
                if key in done:
                    path.pop()
                    continue
                if key in substitutions:
                    done[key] = substitutions[key]
                    path.pop()
                    continue
                waiting = next((d for d in dependencies(key) if d not in done), None)
                if waiting is not None:
                    if waiting in path and waiting not in substitutions:
                        cycle = " -> ".join(path[path.index(waiting):] + [waiting])
                        raise ValueParseError(f"circular .param definitions: {cycle}", element=where or None)
                    path.append(waiting)
                    continue
                name, expression = pending[key]
                local = dict(env)
                local.update({d: done[d] for d in dependencies(key)})
                try:
                    done[key] = self(expression, local)
                except ValueParseError as error:
                    origin = (origins or {}).get(key)
                    raise error.located(element=f".param {name}", **_location(origin)) from None
                path.pop()
        env.update(done)
        return env
