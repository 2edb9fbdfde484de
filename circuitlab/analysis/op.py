"""DC operating point.

Linear circuits are solved directly from ``G x = b_dc`` (capacitors open,
inductors shorted).  Circuits with diodes are solved by
:mod:`circuitlab.analysis.nonlinear` (Newton-Raphson, then gmin stepping, source
stepping and pseudo-transient continuation; :attr:`OperatingPoint.note` says
which aid was needed).
Swing-limited op-amps (TL074) are solved linearly first, which is exact in
their linear region; a single circuit whose linear output lies beyond the
swing is solved again by Newton with the limits (a batch warns instead).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from circuitlab.analysis import engines
from circuitlab.analysis.linear import NotFiniteResult, prepare, solve_stacked
from circuitlab.analysis.mna import assemble
from circuitlab.analysis.nonlinear import solve_operating_point
from circuitlab.analysis.results_op import OperatingPoint
from circuitlab.errors import warn_numerical
from circuitlab.netlist.circuit import Circuit, FlatCircuit

__all__ = ["OperatingPoint", "operating_point", "DENSE_UP_TO"]

#: without the compiled sparse kernels (no ahead-of-time build, numba not loaded) a linear
#: operating point stays dense up to this many unknowns: SuperLU would then import
#: scipy.sparse (~200 ms), more than a dense LU of 1000 unknowns (~20 ms).  With the kernels
#: it takes the sparse path from :data:`circuitlab.analysis.sparse.SPARSE_FROM` unknowns like
#: every analysis (a 900-section ladder: 6.7 ms sparse against 66 ms dense)
DENSE_UP_TO = 1000


def operating_point(
    circuit: Circuit | FlatCircuit,
    *,
    values: Mapping[str, Any] | None = None,
    engine: str = "builtin",
    timeout: float | None = None,
    **options: Any,
) -> OperatingPoint:
    """DC operating point of ``circuit``.

    Parameters
    ----------
    circuit
        A circuit or flattened circuit.
    values
        Element or ``.param`` substitutions; numpy arrays give a batch axis.
    engine
        ``"builtin"`` (default) or ``"ngspice"``
        (:func:`circuitlab.analysis.ngspice.ngspice_op`), which takes ``values``
        without arrays and refuses the Newton options in one line.
    timeout
        Seconds before an ngspice run is stopped (ngspice only).
    **options
        Newton options of :func:`circuitlab.analysis.nonlinear.solve_operating_point`
        for nonlinear circuits; a linear circuit takes none (``TypeError``).

    Returns
    -------
    OperatingPoint

    Raises
    ------
    circuitlab.errors.AnalysisError
        A singular DC matrix, naming the netlist file and the unknowns it
        leaves undetermined (``v(out)``, ``i(V1)``).
    """
    if engines.check_engine(engine) == "ngspice":
        from circuitlab.analysis.ngspice import DEFAULT_TIMEOUT, ngspice_op

        engines.refuse_options("operating_point", options, why={
            name: "the Newton options are the built-in solver's; ngspice uses its own .options"
            for name in options})
        return ngspice_op(engines.ngspice_circuit(circuit, values, "operating_point"),
                          timeout=DEFAULT_TIMEOUT if timeout is None else timeout)
    engines.refuse_options("operating_point", {"timeout": timeout}, engine="builtin",
                           why={"timeout": "only an ngspice run has a timeout"})
    flat = prepare(circuit, values=values)
    if not all(kind.linear for kind in set(flat.element_kinds)):  # diodes: Newton
        return solve_operating_point(flat, **options)
    if options:
        raise TypeError(f"unknown options for a linear operating point: {', '.join(options)}")
    system = assemble(flat, sparse=False if _dense_without_kernels(flat.size) else None)
    try:
        solution = np.real(solve_stacked(system.G, system.b_dc.astype(float), what="DC", flat=flat))
    except NotFiniteResult:
        if system.batch_shape or flat.is_linear:
            raise
        # a swing-limited op-amp whose linear output overflows: its limits keep the answer finite
        return solve_operating_point(flat)
    clipped = _clipped_opamps(flat, solution)
    if clipped:
        if solution.ndim == 1:
            # an output beyond its swing: the linear answer is wrong, solve with the limits
                return solve_operating_point(flat)
        warn_numerical(
            f"op-amp output(s) {', '.join(clipped)} exceed the model's output swing in some "
            "samples; a batched operating point is linear and does not clip them"
        )
    return OperatingPoint(flat=flat, solution=solution, info={"method": "linear"})


def _dense_without_kernels(size: int) -> bool:
    """Whether a linear operating point the sparse path would take is solved dense instead:
    only without the compiled kernels, up to :data:`DENSE_UP_TO` unknowns."""
    from circuitlab.analysis import sparse

    return sparse.SPARSE_FROM <= size <= DENSE_UP_TO and not sparse._kernels_available()


def _clipped_opamps(flat: FlatCircuit, solution: np.ndarray) -> list[str]:
    """Op-amps with output-swing limits whose linear DC output lies outside them."""
    from circuitlab.analysis.swing import outside_swing

    return [path for path, clips in outside_swing(flat, solution).items() if np.any(clips)]
