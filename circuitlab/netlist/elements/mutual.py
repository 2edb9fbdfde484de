"""The mutual inductance kind: ``Kname Lname1 Lname2 k``, a coupling of two inductors.

Linear: ``M = k sqrt(L1 L2)`` enters the inductors' branch rows of the ``C`` matrix
(``V1 = L1 dI1/dt + M dI2/dt`` and the same for the second inductor), so float, batched
and sympy stamps all work.  The inductances are read from the inductors themselves when
the circuit is flattened (:meth:`MutualInductance.link_values`).
"""

from __future__ import annotations

from typing import Any, ClassVar

from circuitlab.data_classes import dataclass
from circuitlab.errors import NetlistError
from circuitlab.expressions import Expression
from circuitlab.netlist.elements.base import COUPLING, Element, format_expression

__all__ = ["MutualInductance"]


def _square_root(value: Any) -> Any:
    """sqrt of a float, a numpy batch or a sympy expression."""
    if type(value).__module__.startswith("sympy"):
        import sympy

        return sympy.sqrt(value)
    import numpy

    return numpy.sqrt(value)


@dataclass(frozen=True)
class MutualInductance(Element):
    """``Kname Lname1 Lname2 k`` with ``|k| <= 1``: ``M = k sqrt(L1 L2)`` between two inductors."""

    inductors: tuple[str, str] = ("", "")
    coupling: Expression = None  # type: ignore[assignment]
    letter: ClassVar[str] = "K"
    kind: ClassVar[str] = "mutual inductance"
    category: ClassVar[str] = COUPLING
    node_count: ClassVar[int] = 0
    value_fields: ClassVar[tuple[str, ...]] = ("coupling",)
    primary_field: ClassVar[str | None] = "coupling"
    pin_names: ClassVar[tuple[str, ...]] = ()
    #: the symbolic path gives M = k sqrt(L1 L2) its own symbol ``M_K1`` (a square root would
    #: leave the rational functions the symbolic determinant works in)
    symbolic: ClassVar[str] = "mutual inductance"

    @classmethod
    def read_card(cls, card):
        words, pairs = card.split(card.words)
        if pairs:
            raise card.error("a mutual inductance takes 'Kname L1 L2 k' (no name=value parameters)")
        card.need(words, 3, "two inductor names and a coupling coefficient")
        if len(words) > 3:
            raise card.error(f"unexpected {words[3]!r} (expected 'Kname L1 L2 k')")
        for name in words[:2]:
            if not name[:1].upper() == "L":
                raise card.error(f"{name!r} is not an inductor (K couples two L elements)")
        if words[0].lower() == words[1].lower():
            raise card.error(f"{words[0]!r} is coupled to itself")
        return cls(card.name, (), inductors=(words[0], words[1]), coupling=card.expression(words[2]),
                   origin=card.origin)

    def write_card(self, override=None):
        coupling = override if override is not None else self.coupling
        return f"{self.name} {self.inductors[0]} {self.inductors[1]} {format_expression(coupling)}"

    def linked_elements(self) -> tuple[str, ...]:
        """The elements whose values the coupling reads (its two inductors), scoped as F/H controls."""
        return self.inductors

    def link_values(self, path: str, linked: tuple[Any, ...]) -> dict[str, Any]:
        """``l1``, ``l2``: the inductances of the flat inductors ``linked`` (refused unless inductors)."""
        values = {}
        for key, flat in zip(("l1", "l2"), linked):
            if getattr(flat.element, "kind", None) != "inductor":
                where = {"source": self.origin.source, "line": self.origin.line} if self.origin else {}
                raise NetlistError(f"{flat.path} is not an inductor (K couples two L elements)",
                                   element=path, **where)
            values[key] = flat.values["value"]
        return values

    def check_values(self, path, values):
        import numpy

        if "coupling" not in values:
            return
        coupling = numpy.asarray(values["coupling"], dtype=float)
        if not numpy.all(numpy.isfinite(coupling)) or numpy.any(numpy.abs(coupling) > 1):
            where = {"source": self.origin.source, "line": self.origin.line} if self.origin else {}
            shown = coupling if coupling.ndim == 0 else coupling[numpy.argmax(numpy.abs(coupling))]
            raise NetlistError(f"coupling coefficient {float(shown):g} is outside -1 <= k <= 1",
                               element=path, **where)

    def stamp(self, stamper, nodes, branches, values, branch_of):
        first = branch_of(self.inductors[0])
        second = branch_of(self.inductors[1])
        if "mutual" in values:  # the symbolic path's symbol (or exact rational) for M
            mutual = values["mutual"]
        else:
            mutual = values["coupling"] * _square_root(values["l1"] * values["l2"])
        # the inductor rows read V(a) - V(b) - s L I = 0; the coupling adds - s M I_other
        stamper.add("C", first, second, -mutual)
        stamper.add("C", second, first, -mutual)
