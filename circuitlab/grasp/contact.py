"""Normal forces of the grasp and the Coulomb limit on the tangential load.

Along the grasp axis the forces balance as in eq. 2.17 (thesis §2.4.3) with the weight term zero
(gravity is tangential to every contact): a tripod's thumb carries ``Ft = (Fi + Fm)·sin(π/3)``, a
bipod's ``Ft = Fi``; the object stays while the tangential load is below ``μs·ΣN``.  The
geometry: docs/grasp.md, "The model".
"""

from __future__ import annotations

from typing import Any

import numpy as np

from circuitlab.sensors.grasp import tripod_thumb_force

__all__ = ["normal_forces", "total_normal_force", "friction_capacity", "holds"]


def normal_forces(grasp: str, index_force: Any, middle_force: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Thumb, index and middle normal forces of a grasp at equilibrium along its axis, N.

    Parameters
    ----------
    grasp
        ``"tripod"`` or ``"bipod"`` (the middle finger is then not in contact).
    index_force, middle_force
        Normal forces the index and middle fingers apply, N (broadcast).

    Examples
    --------
    >>> [round(float(f), 4) for f in normal_forces("tripod", 1.0, 1.0)]
    [1.7321, 1.0, 1.0]
    >>> [round(float(f), 4) for f in normal_forces("bipod", 1.0, 1.0)]
    [1.0, 1.0, 0.0]
    """
    index = np.asarray(index_force, dtype=float)
    middle = np.asarray(middle_force, dtype=float)
    if grasp == "tripod":
        # eq. 2.17 with M·g = 0: the weight is tangential here, not along the thumb
        return tripod_thumb_force(0.0, index, middle), index, middle
    if grasp == "bipod":
        return index.copy(), index, np.zeros_like(middle)
    raise ValueError(f"grasp must be 'tripod' or 'bipod', got {grasp!r}")


def total_normal_force(grasp: str, index_force: Any, middle_force: Any) -> np.ndarray:
    """ΣN over the contacts, N.

    Parameters
    ----------
    grasp
        ``"tripod"`` or ``"bipod"``.
    index_force, middle_force
        Index and middle normal forces, N.

    Examples
    --------
    A tripod's thumb balances index and middle at π/3 (eq. 2.17 without the weight):

    >>> round(float(total_normal_force("tripod", 1.0, 1.0)), 6)  # 1 + 1 + 2·sin(π/3)
    3.732051
    """
    thumb, index, middle = normal_forces(grasp, index_force, middle_force)
    return thumb + index + middle


def friction_capacity(grasp: str, index_force: Any, middle_force: Any, mu: Any) -> np.ndarray:
    """Largest tangential load the contacts hold, ``μ·ΣN`` (Coulomb, summed over contacts), N.

    Parameters
    ----------
    grasp
        ``"tripod"`` or ``"bipod"``.
    index_force, middle_force
        Index and middle normal forces, N.
    mu
        Friction coefficient (static for the holding limit, kinetic for the sliding force).

    Examples
    --------
    >>> round(float(friction_capacity("tripod", 1.0, 1.0, 0.5)), 6)
    1.866025
    """
    return np.asarray(mu, dtype=float) * total_normal_force(grasp, index_force, middle_force)


def holds(tangential_load: Any, grasp: str, index_force: Any, middle_force: Any, mu_static: Any) -> np.ndarray:
    """Whether a static tangential load stays below the static friction limit.

    Parameters
    ----------
    tangential_load
        Load along the contact plane (weight, push), N; its sign does not matter.
    grasp, index_force, middle_force
        As for :func:`normal_forces`.
    mu_static
        Static friction coefficient.

    Examples
    --------
    >>> bool(holds(0.5, "bipod", 1.0, 0.0, 0.3)), bool(holds(0.7, "bipod", 1.0, 0.0, 0.3))
    (True, False)
    """
    load = np.abs(np.asarray(tangential_load, dtype=float))
    return load <= friction_capacity(grasp, index_force, middle_force, mu_static)
