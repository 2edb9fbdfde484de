"""Natural frequencies of a linear(ized) circuit, and whether it is stable.

The natural frequencies are the roots of ``det(G + s C) = 0`` of the circuit's MNA pencil: every
transfer function of the circuit has its poles among them, so one root with a positive real part
makes the circuit unstable whatever its input and output.  An AC analysis of such a circuit still
returns numbers (ngspice's too: it solves ``(G + j w C) x = b`` at each frequency), but they are
the analytic continuation of a transfer function and describe no steady state: the real circuit
oscillates or latches at a rail.  A Sallen-Key low-pass with a gain of 4 (``Q = 1/(3 - K) = -1``)
is such a circuit.

The pencil is split into its connected blocks first (the channels of a board are independent), so
a board costs one small eigenvalue problem per channel; each block's roots are the finite
generalized eigenvalues of ``(-G, C)``, Newton-polished as in
:func:`circuitlab.analysis.linear.transfer_function_zpk`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from circuitlab.analysis.csc import sorted_unique
from circuitlab.analysis.linear import _clean, _finite_eigenvalues, _polish_roots, prepare
from circuitlab.analysis.mna import assemble
from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError
from circuitlab.netlist.circuit import Circuit, FlatCircuit

__all__ = ["NaturalFrequencies", "natural_frequencies", "right_half_plane_roots", "UNSTABLE_RTOL"]

#: a root counts as in the right half-plane when its real part exceeds this fraction of its
#: magnitude: a lossless LC tank or an ideal integrator has its roots on the axis, and QZ
#: leaves them ~1e-13 off it
UNSTABLE_RTOL = 1e-9


@dataclass(frozen=True)
class NaturalFrequencies:
    """The natural frequencies (poles) of a circuit.

    Attributes
    ----------
    poles
        Complex roots of ``det(G + s C)`` in rad/s, sorted by magnitude.
    unknowns
        Number of MNA unknowns of the pencil.
    """

    poles: np.ndarray
    unknowns: int

    @property
    def unstable(self) -> np.ndarray:
        """The poles in the right half-plane (rad/s)."""
        return self.poles[_right_half_plane(self.poles)]

    @property
    def is_stable(self) -> bool:
        """Whether no pole lies in the right half-plane (poles on the axis are marginal, not unstable)."""
        return not bool(np.any(_right_half_plane(self.poles)))

    @property
    def min_damping_ratio(self) -> float:
        """Smallest damping ratio ``-Re(s)/|s|`` of the non-zero poles (1 for real poles, < 0 unstable).

        Examples
        --------
        >>> NaturalFrequencies(np.array([-1.0 + 1.0j, -1.0 - 1.0j, -5.0]), 3).min_damping_ratio
        0.7071067811865475
        """
        nonzero = self.poles[np.abs(self.poles) > 0]
        if not nonzero.size:
            return float("inf")
        return float(np.min(-nonzero.real / np.abs(nonzero)))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary: the poles as ``[real, imag]`` pairs in Hz (``s / 2 pi``)."""
        scaled = self.poles / (2 * np.pi)
        return {"poles_hz": [[float(p.real), float(p.imag)] for p in scaled],
                "unstable_hz": [[float(p.real), float(p.imag)] for p in self.unstable / (2 * np.pi)],
                "stable": self.is_stable, "min_damping_ratio": _finite_or_none(self.min_damping_ratio),
                "unknowns": self.unknowns}


def natural_frequencies(circuit: Circuit | FlatCircuit, *,
                        values: Mapping[str, Mapping[str, Any]] | None = None) -> NaturalFrequencies:
    """The natural frequencies (poles, rad/s) of a linear circuit.

    Parameters
    ----------
    circuit
        A linear circuit (or one linearized through ``values``) without a batch axis.
    values
        Per-element evaluated values by path, e.g. a diode's small-signal conductance.

    Returns
    -------
    NaturalFrequencies

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> rc = Circuit.from_spice("* rc\\nV1 in 0 ac 1\\nR1 in out 1k\\nC1 out 0 1u\\n.end\\n")
    >>> natural_frequencies(rc).poles   # -1/RC
    array([-1000.+0.j])
    """
    flat = prepare(circuit) if isinstance(circuit, Circuit) else circuit
    system = assemble(flat, values)
    if system.batch_shape:
        raise AnalysisError("natural_frequencies takes a single circuit, not a batch")
    G, C = np.asarray(system.G, dtype=float), np.asarray(system.C, dtype=float)
    roots = [_block_roots(G[np.ix_(block, block)], C[np.ix_(block, block)]) for block in _blocks(G, C)]
    poles = _clean(np.concatenate(roots)) if roots else np.zeros(0, dtype=complex)
    return NaturalFrequencies(poles=poles, unknowns=int(G.shape[0]))


def right_half_plane_roots(G: np.ndarray, C: np.ndarray) -> np.ndarray:
    """The natural frequencies (rad/s) of the dense pencil ``G + s C`` in the right half-plane, numpy only.

    With ``G`` invertible (a circuit with a DC solution), ``det(G + s C) = 0`` exactly when
    ``mu = -1/s`` is an eigenvalue of ``G^-1 C``: a standard eigenvalue problem, which numpy solves
    without importing scipy (the check :func:`circuitlab.analysis.ac.ac_analysis` makes of every
    small circuit).  The zero eigenvalues are the infinite roots of a singular ``C``.  A singular
    ``G`` gives an empty result (no check).

    Parameters
    ----------
    G, C
        Real square matrices of the same size.

    Returns
    -------
    numpy.ndarray
        The roots with a real part above :data:`UNSTABLE_RTOL` of their magnitude.

    Examples
    --------
    >>> right_half_plane_roots(np.array([[-2.0]]), np.array([[1.0]])).real   # s C + G = 0 at s = 2
    array([2.])
    """
    try:
        with np.errstate(all="ignore"):
            mu = np.linalg.eigvals(np.linalg.solve(G, C))
    except np.linalg.LinAlgError:
        return np.zeros(0, dtype=complex)
    mu = mu[np.isfinite(mu)]
    if not mu.size:
        return np.zeros(0, dtype=complex)
    mu = mu[np.abs(mu) > 1e-12 * np.max(np.abs(mu))]
    roots = -1.0 / mu.astype(complex)  # complex whatever numpy returned for a real spectrum
    return roots[_right_half_plane(roots)]


def _block_roots(G: np.ndarray, C: np.ndarray) -> np.ndarray:
    if not np.any(C):
        return np.zeros(0, dtype=complex)
    # one QZ: the scale (geometric mean of the finite roots) is taken from the same eigenvalues
    values = _finite_eigenvalues(-G, C, None)
    magnitudes = np.abs(values)
    positive = magnitudes[magnitudes > 0]
    scale = float(np.exp(np.mean(np.log(positive)))) if positive.size else 1e3
    return _polish_roots(G, C, values[magnitudes < 1e10 * scale], scale)


def _blocks(G: np.ndarray, C: np.ndarray) -> list[np.ndarray]:
    """Index sets of the connected blocks of the pattern of ``|G| + |C|``."""
    from circuitlab.netlist.flatten import component_labels

    rows, columns = np.nonzero((G != 0) | (C != 0))
    labels = component_labels(G.shape[0], rows, columns)
    return [np.flatnonzero(labels == label) for label in sorted_unique(labels)]


def _right_half_plane(poles: np.ndarray) -> np.ndarray:
    return poles.real > UNSTABLE_RTOL * np.abs(poles)


def _finite_or_none(value: float) -> float | None:
    return value if np.isfinite(value) else None
