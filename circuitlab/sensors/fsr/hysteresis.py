"""Hysteresis of an FSR load/unload cycle as a percentage of full-scale output (thesis §2.3.3).

:func:`hysteresis` returns a :class:`HysteresisResult`;
:func:`hysteresis_percent` returns its percentage alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import field
from pathlib import Path
from typing import Any

import numpy as np

from circuitlab.analysis.results_export import dataframe, exact_csv_text, json_safe, write_csv
from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError

__all__ = [
    "HysteresisResult",
    "hysteresis",
    "hysteresis_percent",
]


@dataclass(frozen=True)
class HysteresisResult:
    """Result of :func:`hysteresis`.

    Attributes
    ----------
    percent
        ``100 · max_difference / full_scale``.
    max_difference
        Maximum ``|Vout_load(F) − Vout_unload(F)|`` over the overlapping
        force range, V.
    force_at_max
        Force where the maximum occurs, N.
    full_scale
        ``max − min`` of ``Vout`` over the whole cycle (both branches), V.
    overlap
        Force range common to both branches, N.
    force, vout_load, vout_unload
        Both branches interpolated on the forces where their difference is evaluated
        (N and V; empty when not given).
    """

    percent: float
    max_difference: float
    force_at_max: float
    full_scale: float
    overlap: tuple[float, float]
    force: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False, compare=False)
    vout_load: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False, compare=False)
    vout_unload: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False, compare=False)

    def _columns(self) -> dict[str, Any]:
        return {"force_n": self.force, "vout_load_v": self.vout_load, "vout_unload_v": self.vout_unload,
                "difference_v": np.abs(self.vout_load - self.vout_unload)}

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary: the scalars, ``overlap`` and the :meth:`to_csv` columns."""
        return json_safe({"percent": self.percent, "max_difference": self.max_difference,
                          "force_at_max": self.force_at_max, "full_scale": self.full_scale,
                          "overlap": list(self.overlap), **self._columns()})

    def to_csv(self, path: str | Path | None = None, *, inputs: Sequence[str | Path] = ()) -> str:
        """CSV ``force_n,vout_load_v,vout_unload_v,difference_v`` (exact); atomic to ``path``, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def plot(self, *, ax: Any = None) -> Any:
        """Loading and unloading branches against force (:func:`~circuitlab.figures.curve_family_figure`)."""
        from circuitlab.figures import curve_family_figure

        return curve_family_figure(self.force, [self.vout_load, self.vout_unload], ["loading", "unloading"],
                                   xlabel="force (N)", ylabel="Vout (V)", ax=ax,
                                   title=f"hysteresis {self.percent:.3g} % of full scale "
                                         f"(at {self.force_at_max:.3g} N)")


def _branch(force: Any, vout: Any, name: str) -> tuple[np.ndarray, np.ndarray]:
    force_array = np.asarray(force, dtype=float).ravel()
    vout_array = np.asarray(vout, dtype=float).ravel()
    if force_array.shape != vout_array.shape:
        raise AnalysisError(f"{name}: force and vout must have the same length")
    if force_array.size < 2:
        raise AnalysisError(f"{name}: need at least 2 points")
    if not (np.all(np.isfinite(force_array)) and np.all(np.isfinite(vout_array))):
        raise AnalysisError(f"{name}: non-finite values")
    unique, inverse = np.unique(force_array, return_inverse=True)
    if unique.size < 2:
        raise AnalysisError(f"{name}: need at least 2 distinct forces")
    averaged = np.bincount(inverse, weights=vout_array) / np.bincount(inverse)
    return unique, averaged


def hysteresis(force_load: Any, vout_load: Any, force_unload: Any, vout_unload: Any) -> HysteresisResult:
    """Hysteresis of a load/unload cycle as % of full-scale output (thesis §2.3.3).

    Each branch is sorted by force (samples at equal force are averaged) and
    linearly interpolated.  The difference of two piecewise-linear functions
    is piecewise linear with breakpoints at the union of both branches'
    forces, so its maximum over the overlapping force range is found
    exactly by evaluating there.  Full scale is ``max − min`` of all
    ``Vout`` samples of the cycle.  For several cycles, call once per cycle.

    Parameters
    ----------
    force_load, vout_load
        Loading branch: force (N) and output (V), any order.
    force_unload, vout_unload
        Unloading branch.

    Examples
    --------
    >>> import numpy as np
    >>> f = np.linspace(0.0, 10.0, 11)
    >>> result = hysteresis(f, 4 - 0.3 * f + 0.1 * np.sin(np.pi * f / 10),
    ...                     f, 4 - 0.3 * f - 0.1 * np.sin(np.pi * f / 10))
    >>> round(result.percent, 6)  # 0.2 V of a 3.0 V span
    6.666667
    """
    load_force, load_vout = _branch(force_load, vout_load, "loading branch")
    unload_force, unload_vout = _branch(force_unload, vout_unload, "unloading branch")
    low = max(load_force[0], unload_force[0])
    high = min(load_force[-1], unload_force[-1])
    if not low < high:
        raise AnalysisError("loading and unloading branches do not overlap in force")
    grid = np.union1d(load_force, unload_force)
    grid = np.union1d(grid[(grid >= low) & (grid <= high)], [low, high])
    load_on_grid, unload_on_grid = np.interp(grid, load_force, load_vout), np.interp(grid, unload_force, unload_vout)
    difference = np.abs(load_on_grid - unload_on_grid)
    index = int(np.argmax(difference))
    all_vout = np.concatenate([np.asarray(vout_load, dtype=float).ravel(), np.asarray(vout_unload, dtype=float).ravel()])
    full_scale = float(all_vout.max() - all_vout.min())
    if full_scale <= 0.0:
        raise AnalysisError("the cycle has zero full-scale output: hysteresis is undefined")
    return HysteresisResult(
        percent=float(100.0 * difference[index] / full_scale),
        max_difference=float(difference[index]),
        force_at_max=float(grid[index]),
        full_scale=full_scale,
        overlap=(float(low), float(high)),
        force=grid,
        vout_load=load_on_grid,
        vout_unload=unload_on_grid,
    )


def hysteresis_percent(force_load: Any, vout_load: Any, force_unload: Any, vout_unload: Any) -> float:
    """``hysteresis(...).percent``: the largest |ΔVout| at equal force, as % of the full-scale output.

    Parameters
    ----------
    force_load, vout_load
        Loading branch: force (N) and output (V), any order.
    force_unload, vout_unload
        Unloading branch.

    Examples
    --------
    >>> hysteresis_percent([0, 1, 2], [0, 1, 2], [0, 1, 2], [0, 1.5, 2])
    25.0
    """
    return hysteresis(force_load, vout_load, force_unload, vout_unload).percent
