"""The results of the family sweeps: AC responses and DC curves over a grid of values.

:class:`SweepAxis` is one swept name and its values; :class:`AcFamily` and :class:`DcFamily`
come from :func:`circuitlab.analysis.sweep.ac_family` and :func:`~circuitlab.analysis.sweep.dc_family`.
Shapes: the family axes first, frequency (or the swept variable) last.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import field
from pathlib import Path
from typing import Any

import numpy as np

from circuitlab.analysis.results_export import csv_text, dataframe, plain, write_csv
from circuitlab.budgets import require
from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError, ValueParseError
from circuitlab.values import format_spice, parse_value

__all__ = ["SweepAxis", "AcFamily", "DcFamily"]


@dataclass(frozen=True)
class SweepAxis:
    """One swept name and its values.

    Attributes
    ----------
    name
        Element designator (``R4``, ``X1.R2``) or ``.param`` name (``RW``, ``F``).
    values
        The values, shape ``(n,)``.
    log
        Whether the values were spaced logarithmically (plots use a log axis).
    """

    name: str
    values: np.ndarray
    log: bool = False

    def __post_init__(self) -> None:
        values = np.atleast_1d(np.asarray(self.values, dtype=float))
        if values.ndim != 1 or values.size == 0:
            raise AnalysisError(f"sweep of {self.name}: need a non-empty list of values")
        if not np.all(np.isfinite(values)):
            raise AnalysisError(f"sweep of {self.name}: values must be finite")
        values.setflags(write=False)
        object.__setattr__(self, "values", values)

    @classmethod
    def parse(cls, text: str) -> "SweepAxis":
        """Parse ``NAME=start:stop:points[:log]`` or ``NAME=v1,v2,...`` (SPICE numbers).

        Examples
        --------
        >>> SweepAxis.parse("R4=1k:10k:3:log").values.tolist()
        [1000.0, 3162.2776601683795, 10000.0]
        >>> SweepAxis.parse("RW=1k,2.2k,30k").values.tolist()
        [1000.0, 2200.0, 30000.0]
        """
        name, sep, spec = text.partition("=")
        name, spec = name.strip(), spec.strip()
        if not sep or not name or not spec:
            raise ValueParseError(f"expected NAME=start:stop:points[:log] or NAME=v1,v2,..., got {text!r}")
        try:
            if ":" in spec:
                parts = spec.split(":")
                if len(parts) not in (3, 4) or (len(parts) == 4 and parts[3].strip().lower() not in ("log", "lin")):
                    raise ValueParseError(f"expected start:stop:points[:log], got {spec!r}")
                start, stop = parse_value(parts[0]), parse_value(parts[1])
                try:
                    points = int(parts[2])
                except ValueError:
                    raise ValueParseError(f"the number of points must be an integer, got {parts[2]!r}") from None
                if points < 1:
                    raise ValueParseError(f"need at least 1 point, got {points}")
                require("sweep_points", points, f"--param {text.strip()!r}")
                log = len(parts) == 4 and parts[3].strip().lower() == "log"
                if log:
                    if start <= 0 or stop <= 0:
                        raise ValueParseError("a log sweep needs start and stop > 0")
                    values = np.geomspace(start, stop, points)
                else:
                    values = np.linspace(start, stop, points)
                return cls(name, values, log)
            values = [parse_value(v) for v in spec.split(",") if v.strip()]
        except ValueParseError as error:
            raise ValueParseError(f"--param {name}: {error.message}") from None
        if not values:
            raise ValueParseError(f"--param {name}: no values")
        positive = all(v > 0 for v in values)
        log = positive and len(values) > 2 and max(values) / min(values) > 10
        return cls(name, np.array(values), log)

    def label(self, value: float) -> str:
        """Legend text of one swept value to 4 significant digits, e.g. ``R4=1.5k``, ``R4=1.489k``."""
        return f"{self.name}={format_spice(float(f'{float(value):.4g}'))}"


def _combinations(axes: Sequence[SweepAxis]) -> list[dict[str, float]]:
    return [dict(zip((a.name for a in axes), values))
            for values in itertools.product(*(a.values.tolist() for a in axes))]


@dataclass(frozen=True)
class AcFamily:
    """AC responses over a grid of element / ``.param`` values.

    Attributes
    ----------
    axes
        The swept axes (the family's leading dimensions, in order).
    frequency
        Frequencies in Hz, shape ``(n_freq,)``.
    response
        Complex ``V(node)/V(input)``, shape ``(n1, n2, ..., n_freq)``.
    node
        The output node.
    title
        Title of the circuit.
    """

    axes: tuple[SweepAxis, ...]
    frequency: np.ndarray
    response: np.ndarray
    node: str
    title: str = ""
    metadata: Mapping[str, Any] = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, ...]:
        """Family shape ``(n1, n2, ...)``: one entry per swept axis, frequency excluded."""
        return tuple(axis.values.size for axis in self.axes)

    @property
    def magnitude_db(self) -> np.ndarray:
        """``20 log10 |response|`` in dB, same shape as ``response`` (``-inf`` at exact zeros)."""
        with np.errstate(divide="ignore"):
            return 20 * np.log10(np.abs(self.response))

    def phase_deg(self, *, unwrap: bool = True) -> np.ndarray:
        """Phase of ``response`` in degrees, unwrapped along frequency unless ``unwrap=False``."""
        phase = np.angle(self.response)
        return np.degrees(np.unwrap(phase, axis=-1) if unwrap else phase)

    def minus_3db_points(self) -> list[np.ndarray]:
        """−3 dB frequencies (Hz) of each member, in :meth:`combinations` order.

        Each member is analysed again on its own, so its corners are refined on
        its exact response (:meth:`circuitlab.analysis.ac.AcResult.minus_3db_points`).
        """
        from circuitlab.analysis.ac import ac_analysis

        options = dict(self.metadata.get("analysis", {}))
        if "circuit" not in options:
            raise AnalysisError("this family carries no circuit to refine its -3 dB points on")
        circuit = options.pop("circuit")
        return [ac_analysis(circuit, frequencies=self.frequency, values=combination or None,
                            **options).minus_3db_points() for combination in self.combinations()]

    def combinations(self) -> list[dict[str, float]]:
        """The swept values of each family member, in C order of the leading axes."""
        return _combinations(self.axes)

    # ---------------------------------------------------------------- export
    def _columns(self) -> dict[str, np.ndarray]:
        """Long format: one column per swept name, then ``freq_hz, mag_db, phase_deg``."""
        members = max(len(self.combinations()), 1)
        columns = {axis.name: np.repeat([c[axis.name] for c in self.combinations()], self.frequency.size)
                   for axis in self.axes}
        columns["freq_hz"] = np.tile(self.frequency, members)
        columns["mag_db"] = self.magnitude_db.reshape(-1)
        columns["phase_deg"] = self.phase_deg().reshape(-1)
        return columns

    def to_csv(self, path: str | Path | None = None, *, inputs: Sequence[str | Path] = ()) -> str:
        """Long-format CSV: one column per swept name, then ``freq_hz,mag_db,phase_deg``."""
        return write_csv(csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able data: the swept axes, ``frequency_hz`` and ``response`` (``re``/``im``)."""
        return {"node": self.node, "title": self.title,
                "axes": [{"name": axis.name, "values": plain(axis.values), "log": axis.log} for axis in self.axes],
                "frequency_hz": plain(self.frequency), "response": plain(self.response)}

    def plot(self, **options: Any) -> Any:
        """Every member's Bode plot: :func:`circuitlab.figures.family_figure` (options passed on).

        Returns
        -------
        matplotlib.figure.Figure
        """
        from circuitlab.figures import family_figure

        labels = [", ".join(a.label(c[a.name]) for a in self.axes) for c in self.combinations()] or [
            f"V({self.node})"]
        options.setdefault("title", self.title)
        options.setdefault("parameter", ", ".join(axis.name for axis in self.axes))
        return family_figure(self.frequency, self.response.reshape(-1, self.frequency.size), labels, **options)


@dataclass(frozen=True)
class DcFamily:
    """DC transfer curves ``V(node)`` against a swept ``variable``, over a grid of other values.

    ``output`` has shape ``(n1, n2, ..., n_x)``: the family axes first, the
    variable last.
    """

    axes: tuple[SweepAxis, ...]
    variable: SweepAxis
    output: np.ndarray
    node: str
    title: str = ""
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def combinations(self) -> list[dict[str, float]]:
        """The swept values of each family curve, in C order of the leading axes."""
        return _combinations(self.axes)

    # ---------------------------------------------------------------- export
    def _columns(self, value_column: str = "vout") -> dict[str, np.ndarray]:
        """Long format: swept family names, the variable, then ``vout`` (V(node))."""
        points = self.variable.values.size
        members = max(len(self.combinations()), 1)
        columns = {axis.name: np.repeat([c[axis.name] for c in self.combinations()], points)
                   for axis in self.axes}
        columns[self.variable.name] = np.tile(self.variable.values, members)
        columns[value_column] = np.asarray(self.output, dtype=float).reshape(-1)
        return columns

    def to_csv(self, path: str | Path | None = None, *, inputs: Sequence[str | Path] = (),
               value_column: str = "vout") -> str:
        """Long-format CSV: swept family names, the variable, then ``vout`` (V(node))."""
        return write_csv(csv_text(self._columns(value_column)), path, inputs)

    def to_dataframe(self, *, value_column: str = "vout") -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns(value_column))

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able data: the family axes, the variable and ``output`` (V)."""
        return {"node": self.node, "title": self.title,
                "axes": [{"name": axis.name, "values": plain(axis.values), "log": axis.log} for axis in self.axes],
                "variable": {"name": self.variable.name, "values": plain(self.variable.values),
                             "log": self.variable.log},
                "output": plain(np.asarray(self.output, dtype=float))}

    def plot(self, *, ax: Any = None, xlabel: str | None = None, **options: Any) -> Any:
        """One curve per member: :func:`circuitlab.figures.curve_family_figure` (options passed on).

        Returns
        -------
        matplotlib.figure.Figure
        """
        from circuitlab.figures import curve_family_figure

        labels = [", ".join(a.label(c[a.name]) for a in self.axes) for c in self.combinations()] or [
            f"V({self.node})"]
        options.setdefault("title", self.title)
        options.setdefault("ylabel", f"V({self.node}) (V)")
        options.setdefault("xscale", "log" if self.variable.log else "linear")
        return curve_family_figure(self.variable.values, np.asarray(self.output).reshape(-1, self.variable.values.size),
                                   labels, xlabel=xlabel or self.variable.name, ax=ax, **options)
