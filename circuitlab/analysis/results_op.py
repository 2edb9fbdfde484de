"""The result of a DC operating point: node voltages and branch currents.

:class:`OperatingPoint` comes from :func:`circuitlab.analysis.op.operating_point` (built-in
engine, linear or Newton) and from :func:`circuitlab.analysis.ngspice.ngspice_op`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import field
from typing import Any

import numpy as np

from circuitlab.analysis.results_export import dataframe, write_csv
from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError
from circuitlab.netlist.circuit import FlatCircuit

__all__ = ["OperatingPoint"]


@dataclass(frozen=True)
class OperatingPoint:
    """Node voltages and branch currents at DC.

    Attributes
    ----------
    flat
        The flattened circuit solved.
    solution
        MNA unknowns, shape ``batch + (n,)``.
    info
        Solver information for nonlinear solves: ``method`` (``"newton"``, or the
        convergence aid that solved it: ``"gmin stepping"``, ``"source stepping"``,
        ``"pseudo-transient continuation"``), ``iterations`` and, when an aid was
        needed, a one-line ``note``.
    """

    flat: FlatCircuit
    solution: np.ndarray
    info: Mapping[str, Any] = field(default_factory=dict)

    def voltage(self, node: str, reference: str | None = None) -> Any:
        """V(node) - V(reference) in volts."""
        index = self.flat.node(node)
        value = self.solution[..., index] if index >= 0 else np.zeros(self.solution.shape[:-1])
        if reference is not None:
            ref = self.flat.node(reference)
            if ref >= 0:
                value = value - self.solution[..., ref]
        return value[()] if np.ndim(value) == 0 else value

    def current(self, element: str) -> Any:
        """Branch current of a voltage source, inductor or controlled voltage source (A)."""
        value = self.solution[..., self.flat.branch_of(element)]
        return value[()] if np.ndim(value) == 0 else value

    @property
    def note(self) -> str | None:
        """One line saying which DC convergence aid solved the circuit, or ``None`` (plain Newton)."""
        note = self.info.get("note")
        return str(note) if note else None

    @property
    def voltages(self) -> dict[str, float]:
        """Every node voltage by node name (single solution)."""
        nodes = self.flat.nodes
        if self.solution.ndim == 1:  # one list conversion, not a numpy scalar per node
            return dict(zip(nodes, [value + 0.0 for value in self.solution[:len(nodes)].tolist()]))
        return {node: float(self.solution[..., i]) + 0.0 for i, node in enumerate(nodes)}

    @property
    def currents(self) -> dict[str, float]:
        """Every branch current by element path (single solution)."""
        # only the elements with a branch current (a large netlist is mostly resistors and capacitors)
        with_branches = self.flat.of_kinds(lambda kind: kind.branch_count > 0)
        values = self.solution.tolist() if self.solution.ndim == 1 else None
        result = {}
        for flat in with_branches:
            for k in self.flat.branch_index[flat.path.lower()]:
                result[flat.path] = (values[k] if values is not None else float(self.solution[..., k])) + 0.0
        return result

    # ---------------------------------------------------------------- export
    def _columns(self) -> dict[str, np.ndarray]:
        if self.solution.ndim != 1:
            raise AnalysisError("a table of the operating point needs a single solution; index the batch first")
        names = [f"v({node})" for node in self.voltages] + [f"i({path})" for path in self.currents]
        values = list(self.voltages.values()) + list(self.currents.values())
        return {"quantity": np.array(names, dtype=object), "value": np.array(values, dtype=float)}

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary: ``{"voltages": {...}, "currents": {...}, "info": {...}}``."""
        return {"voltages": self.voltages, "currents": self.currents,
                "info": {k: v for k, v in self.info.items() if isinstance(v, (int, float, str, bool))}}

    def to_csv(self, path: str | os.PathLike[str] | None = None, *,
               inputs: Sequence[str | os.PathLike[str]] = ()) -> str:
        """CSV ``quantity,value``: ``v(node)`` rows (V), then ``i(element)`` rows (A); atomic when ``path`` is given."""
        lines = ["quantity,value"] + [f"v({node}),{value:.10g}" for node, value in self.voltages.items()]
        lines += [f"i({path}),{value:.10g}" for path, value in self.currents.items()]
        return write_csv("\n".join(lines) + "\n", path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def to_json(self) -> str:
        """One-line JSON of :meth:`to_dict`."""
        return json.dumps(self.to_dict())
