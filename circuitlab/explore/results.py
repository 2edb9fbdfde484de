"""Results of the design search: the targets as searched, each candidate, the exploration.

:class:`DesignExploration` holds the ranked candidates, the Pareto front and the figure of
merit's weights; it prints a table, exports like every result (``to_dict`` JSON-safe,
``to_csv`` exact and atomic, ``to_dataframe``) and plots the front
(:func:`circuitlab.explore.plots.pareto_figure`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import field
from typing import Any

import numpy as np

from circuitlab.analysis.results_export import dataframe, exact_csv_text, json_safe, write_csv
from circuitlab.data_classes import dataclass
from circuitlab.explore.space import SearchSpace

__all__ = ["DEFAULT_WEIGHTS", "SearchTarget", "DesignCandidate", "DesignExploration"]

#: default weights of the figure-of-merit terms (the order of concerns they set: docs/explore.md,
#: "The figure of merit")
DEFAULT_WEIGHTS: dict[str, float] = {
    "yield": 10.0, "worst_case": 2.0, "error": 1.0, "sensitivity": 0.1,
    "distinct": 0.05, "parts": 0.01, "uncommon": 0.2,
}

# ----------------------------------------------------------------- the targets
@dataclass(frozen=True)
class SearchTarget:
    """A ``[spec]`` target as the search measures it.

    Attributes
    ----------
    name
        The target's key in ``[spec]``.
    lower, upper
        Limits (``None``: unbounded), in :attr:`unit`.
    centre, half_window
        Centre of the accepted window and its half width, for the error term.
    unit
        Unit of the values.
    definition
        How it is measured (one line).
    normalization
        How sensitivities are normalized (``relative``, ``db``, ``phase_deg``).
    """

    name: str
    lower: float | None
    upper: float | None
    centre: float
    half_window: float
    unit: str
    definition: str
    normalization: str = "relative"

    def accepts(self, values: np.ndarray) -> np.ndarray:
        """Boolean array: each value within the limits (NaN fails)."""
        values = np.asarray(values, dtype=float)
        ok = np.isfinite(values)
        if self.lower is not None:
            ok &= values >= self.lower
        if self.upper is not None:
            ok &= values <= self.upper
        return ok


# ----------------------------------------------------------------- the results
@dataclass(frozen=True)
class DesignCandidate:
    """One combination of values and its figures.

    Attributes
    ----------
    rank
        1 = smallest figure of merit.
    values
        Part name -> value (every free and tied part).
    achieved
        Target name -> nominal value.
    worst_case
        Target name -> (low, high) of the linearized worst case.
    sensitivity
        Target name -> Σ_x |S^q_x|.
    yield_fraction
        Monte Carlo yield of all targets (``None`` when not computed).
    target_yields
        Target name -> Monte Carlo yield of that target alone (empty when not computed).
    terms
        Term name -> unweighted value (see the module docstring).
    fom
        Σ weight·term (smaller is better).
    pareto
        Whether it is on the Pareto front.
    """

    rank: int
    values: Mapping[str, float]
    achieved: Mapping[str, float]
    worst_case: Mapping[str, tuple[float, float]]
    sensitivity: Mapping[str, float]
    yield_fraction: float | None
    target_yields: Mapping[str, float]
    terms: Mapping[str, float]
    fom: float
    pareto: bool = False

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form (non-finite numbers as None)."""
        return json_safe({"rank": self.rank, "values": dict(self.values), "achieved": dict(self.achieved),
                          "worst_case": {k: list(v) for k, v in self.worst_case.items()},
                          "sensitivity": dict(self.sensitivity), "yield": self.yield_fraction,
                          "target_yields": dict(self.target_yields), "terms": dict(self.terms), "fom": self.fom,
                          "pareto": self.pareto})


@dataclass(frozen=True)
class DesignExploration:
    """Result of :func:`explore_design`.

    Attributes
    ----------
    design
        Design name.
    space
        The search space.
    targets
        The targets searched against.
    skipped
        Targets not searched and why (one line each).
    notes
        What to know about the targets searched (one line each).
    weights
        Weights of the figure-of-merit terms.
    candidates
        The best candidates, best first (Monte Carlo yield known for these).
    pareto
        The Pareto front of the shortlist over (1 − yield, error, sensitivity,
        distinct values), by figure of merit.
    searched
        Number of combinations evaluated.
    mc_samples, seed
        Monte Carlo samples per shortlisted candidate and their seed.
    shortlisted
        Number of candidates whose yield was computed.
    elapsed
        Wall time of the search, s.
    cross_check
        Largest relative difference between the batched values of the best
        candidate and the design's own scalar spec evaluation with its values.
    evaluated
        Every shortlisted candidate (yield known), best first.
    """

    design: str
    space: SearchSpace
    targets: tuple[SearchTarget, ...]
    skipped: tuple[str, ...]
    notes: tuple[str, ...]
    weights: Mapping[str, float]
    candidates: tuple[DesignCandidate, ...]
    pareto: tuple[DesignCandidate, ...]
    searched: int
    mc_samples: int
    seed: int
    shortlisted: int
    elapsed: float
    cross_check: float = float("nan")
    evaluated: tuple[DesignCandidate, ...] = field(default=(), repr=False)

    @property
    def best(self) -> DesignCandidate:
        """The top-ranked candidate."""
        return self.candidates[0]

    def find(self, **values: float) -> DesignCandidate | None:
        """The candidate (ranked or Pareto) with these part values (relative 1e-6), or ``None``."""
        for item in (*self.candidates, *self.pareto):
            if all(abs(item.values[k.upper()] - v) <= 1e-6 * abs(v) for k, v in values.items()):
                return item
        return None

    def definition(self) -> str:
        """The figure of merit with the weights used."""
        w = self.weights
        return (f"FOM = {w['yield']:g}*(1 - yield) + {w['worst_case']:g}*worst_case + {w['error']:g}*error + "
                f"{w['sensitivity']:g}*sensitivity + {w['distinct']:g}*distinct + {w['parts']:g}*parts + "
                f"{w['uncommon']:g}*uncommon (smaller is better)")

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary (non-finite numbers as None)."""
        return json_safe({
            "design": self.design, "searched": self.searched, "mc_samples": self.mc_samples, "seed": self.seed,
            "shortlisted": self.shortlisted, "elapsed_s": self.elapsed, "cross_check": self.cross_check,
            "space": [{"parts": list(v.parts), "series": v.series, "range": list(v.value_range),
                       "values": len(v.values)} for v in self.space.variables],
            "fixed": list(self.space.fixed),
            "targets": [{"name": t.name, "lower": t.lower, "upper": t.upper, "unit": t.unit,
                         "definition": t.definition} for t in self.targets],
            "skipped": list(self.skipped), "notes": list(self.notes), "weights": dict(self.weights), "figure_of_merit": self.definition(),
            "candidates": [c.to_dict() for c in self.candidates],
            "pareto": [c.to_dict() for c in self.pareto],
        })

    def _columns(self) -> dict[str, Any]:
        parts = [p for v in self.space.variables for p in v.parts]
        names = [t.name for t in self.targets]
        rows = [(label, c) for label, items in (("ranked", self.candidates), ("pareto", self.pareto)) for c in items]
        columns: dict[str, Any] = {"set": [label for label, _ in rows], "rank": [c.rank for _, c in rows]}
        columns.update({p: [c.values[p] for _, c in rows] for p in parts})
        columns.update({n: [c.achieved[n] for _, c in rows] for n in names})
        columns["yield"] = [c.yield_fraction for _, c in rows]
        # "term_": the yield term (1 - yield) would otherwise repeat the yield column's name
        columns.update({f"term_{t}": [c.terms[t] for _, c in rows] for t in DEFAULT_WEIGHTS})
        columns.update({"fom": [c.fom for _, c in rows], "pareto": [int(c.pareto) for _, c in rows]})
        return columns

    def to_csv(self, path: Any = None, *, inputs: Sequence[Any] = ()) -> str:
        """``set,rank,<parts>,<targets>,yield,term_<term>...,fom,pareto`` rows, exact; atomic, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def table(self, count: int | None = None, *, pareto: bool = False) -> str:
        """Fixed-width table of the candidates (or of the Pareto front), each term shown."""
        from circuitlab.values import format_engineering

        items = self.pareto if pareto else self.candidates
        items = items if count is None else items[:count]
        parts = [p for v in self.space.variables for p in v.parts]
        unit = {"R": "Ω", "C": "F"}
        letter = {p: v.letter for v in self.space.variables for p in v.parts}
        head = ["rank", *parts, *(t.name for t in self.targets), "yield", "wc", "err", "sens", "dist", "unc", "FOM"]
        rows = [head]
        for c in items:
            rows.append([str(c.rank), *(format_engineering(c.values[p], unit[letter[p]], digits=3) for p in parts),
                         *(f"{c.achieved[t.name]:.5g}" for t in self.targets),
                         "-" if c.yield_fraction is None else f"{100 * c.yield_fraction:.1f}%",
                         f"{c.terms['worst_case']:.2g}", f"{c.terms['error']:.3f}", f"{c.terms['sensitivity']:.3g}",
                         f"{c.terms['distinct']:g}", f"{c.terms['uncommon']:g}", f"{c.fom:.4f}"])
        widths = [max(len(r[i]) for r in rows) for i in range(len(head))]
        return "\n".join("  ".join(cell.rjust(w) for cell, w in zip(r, widths)) for r in rows)

    def plot(self, ax: Any = None) -> Any:
        """Pareto plot (:func:`circuitlab.explore.plots.pareto_figure`); returns the figure."""
        from circuitlab.explore.plots import pareto_figure

        return pareto_figure(self, ax=ax)
