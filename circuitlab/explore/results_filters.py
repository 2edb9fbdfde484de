"""Results of the filter-stage value search: :class:`FilterCandidate` and :class:`FilterExploration`.

They come from :func:`circuitlab.explore.filters.explore_highpass_rc` and
:func:`~circuitlab.explore.filters.explore_sallen_key` and export like every result (``to_dict``
JSON-safe, ``to_csv`` exact and atomic, ``to_dataframe``, ``plot`` through :mod:`circuitlab.figures`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from circuitlab.analysis.results_export import dataframe, exact_csv_text, json_safe, write_csv
from circuitlab.data_classes import dataclass
from circuitlab.values import format_engineering

__all__ = ["FilterCandidate", "FilterExploration"]


@dataclass(frozen=True)
class FilterCandidate:
    """One choice of component values for a filter stage.

    Attributes
    ----------
    rank
        1 = smallest error.
    values
        Component name -> value (Ω or F).
    achieved
        Quantity (``"fc"``, ``"f0"``, ``"zeta"``) -> value.
    errors
        Quantity -> relative error ``achieved/target − 1``.
    error
        ``sqrt(Σ errors²)``, the ranking key.
    sensitivities
        Quantity -> {component -> ``∂ln q/∂ln x``}.
    worst_case
        Quantity -> (min, max) over all corners of the tolerances.
    sigma
        Quantity -> relative 1-σ spread from the sensitivities with
        uniformly distributed values (``tol/√3``).
    """

    rank: int
    values: Mapping[str, float]
    achieved: Mapping[str, float]
    errors: Mapping[str, float]
    error: float
    sensitivities: Mapping[str, Mapping[str, float]]
    worst_case: Mapping[str, tuple[float, float]]
    sigma: Mapping[str, float]

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form (non-finite numbers as None)."""
        return json_safe({
            "rank": self.rank,
            "values": dict(self.values),
            "achieved": dict(self.achieved),
            "errors": dict(self.errors),
            "error": self.error,
            "sensitivities": {q: dict(s) for q, s in self.sensitivities.items()},
            "worst_case": {q: list(v) for q, v in self.worst_case.items()},
            "sigma_relative": dict(self.sigma),
        })


@dataclass(frozen=True)
class FilterExploration:
    """Result of :func:`~circuitlab.explore.filters.explore_highpass_rc` / :func:`~circuitlab.explore.filters.explore_sallen_key`.

    Attributes
    ----------
    kind
        ``"highpass-rc"`` or ``"sallen-key-highpass"``.
    targets
        Quantity -> target value.
    series
        Resistor series and capacitor series (``{"R": "E24", "C": "E12"}``;
        ``C`` is ``"fixed"`` when the capacitor was given).
    tolerances
        Component name -> relative tolerance used for the spread.
    candidates
        The best choices, smallest error first.
    searched
        Number of value combinations evaluated.
    """

    kind: str
    targets: Mapping[str, float]
    series: Mapping[str, str]
    tolerances: Mapping[str, float]
    candidates: tuple[FilterCandidate, ...]
    searched: int

    @property
    def best(self) -> FilterCandidate:
        """The top-ranked candidate."""
        return self.candidates[0]

    def find(self, **values: float) -> FilterCandidate | None:
        """The candidate with these component values (rel. tol. 1e-6), or ``None``."""
        for item in self.candidates:
            if all(abs(item.values[k] - v) <= 1e-6 * abs(v) for k, v in values.items()):
                return item
        return None

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary (non-finite numbers as None)."""
        return json_safe({
            "kind": self.kind,
            "targets": dict(self.targets),
            "series": dict(self.series),
            "tolerances": dict(self.tolerances),
            "searched": self.searched,
            "candidates": [c.to_dict() for c in self.candidates],
        })

    def _columns(self) -> dict[str, Any]:
        names = list(self.candidates[0].values) if self.candidates else []
        quantities = list(self.targets)
        columns: dict[str, Any] = {"rank": [c.rank for c in self.candidates]}
        columns.update({name: [c.values[name] for c in self.candidates] for name in names})
        columns.update({q: [c.achieved[q] for c in self.candidates] for q in quantities})
        columns.update({f"error_{q}": [c.errors[q] for c in self.candidates] for q in quantities})
        columns["error"] = [c.error for c in self.candidates]
        columns.update({f"wc_min_{q}": [c.worst_case[q][0] for c in self.candidates] for q in quantities})
        columns.update({f"wc_max_{q}": [c.worst_case[q][1] for c in self.candidates] for q in quantities})
        return columns

    def to_csv(self, path: str | Path | None = None, *, inputs: Sequence[str | Path] = ()) -> str:
        """One row per candidate (numbers exact); written atomically when ``path`` is given, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def plot(self, *, ax: Any = None, quantity: str | None = None) -> Any:
        """Worst-case range of ``quantity`` (default the first target) per candidate, target as a line.

        :func:`circuitlab.figures.range_bars_figure`; returns the Figure.
        """
        from circuitlab.figures import range_bars_figure

        quantity = quantity or next(iter(self.targets))
        labels = [f"{c.rank}: " + ", ".join(f"{n} {format_engineering(v, digits=3)}" for n, v in c.values.items())
                  for c in self.candidates]
        return range_bars_figure(labels, [c.worst_case[quantity][0] for c in self.candidates],
                                 [c.worst_case[quantity][1] for c in self.candidates], xlabel=quantity,
                                 reference=self.targets[quantity], title=f"{self.kind}: worst case of {quantity}",
                                 ax=ax)

    def table(self) -> str:
        """Fixed-width text table of the candidates."""
        quantities = list(self.targets)
        names = list(self.candidates[0].values) if self.candidates else []
        units = {"fc": "Hz", "f0": "Hz", "zeta": ""}
        head = " ".join(f"{n:>8}" for n in names)
        qhead = " ".join(f"{q:>10} {'err':>7}" for q in quantities)
        whead = " ".join(f"{q + ' worst case':>23}" for q in quantities)
        lines = [f"{'rank':>4} {head} {qhead} {whead}"]
        for c in self.candidates:
            vals = " ".join(f"{format_engineering(c.values[n], digits=3):>8}" for n in names)
            qs = " ".join(f"{format_engineering(c.achieved[q], units[q], digits=4):>10} {c.errors[q] * 100:>+6.2f}%"
                          for q in quantities)
            wc = " ".join(f"{format_engineering(c.worst_case[q][0], digits=4):>10} .. "
                          f"{format_engineering(c.worst_case[q][1], units[q], digits=4):<10}" for q in quantities)
            lines.append(f"{c.rank:>4} {vals} {qs} {wc}")
        if self.candidates:
            best = self.candidates[0]
            for q in quantities:
                sens = ", ".join(f"S({n}) = {s:+.3g}" for n, s in best.sensitivities[q].items())
                lines.append(f"sensitivities of {q} (rank 1): {sens}")
        return "\n".join(lines)
