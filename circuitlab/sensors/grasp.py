"""Grasp-force relations of the instrumented objects (thesis §2.4.3 and §2.5.2).

Tripod-grasp equilibrium (eq. 2.17), ``Ft = M·g + (Fi + Fm)·sin(π/3)`` with friction neglected,
and the projections of the finger forces on the object's frontal plane at pitch θc (eq. 2.18,
every Y component positive as printed).  The reading of eq. 2.18 and the thesis' 0.12 N
(± 0.06) equilibrium error: docs/sensors.md, "Grasp".
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError

__all__ = [
    "STANDARD_GRAVITY",
    "FingerForceProjections",
    "tripod_thumb_force",
    "tripod_equilibrium_error",
    "finger_force_projections",
]

#: Standard gravity, m/s².
STANDARD_GRAVITY = 9.80665
_FINGER_ANGLE = math.pi / 6  # 30° between X and index / middle forces


def _check_mass(mass: Any) -> np.ndarray:
    m = np.asarray(mass, dtype=float)
    if np.any(~np.isfinite(m)) or np.any(m < 0):
        raise AnalysisError("mass must be finite and >= 0 kg")
    return m


def tripod_thumb_force(mass: Any, index_force: Any, middle_force: Any, *, gravity: float = STANDARD_GRAVITY) -> np.ndarray:
    """Thumb force of a static tripod grasp, eq. 2.17: ``M·g + (Fi + Fm)·sin(π/3)``.

    Parameters
    ----------
    mass
        Object mass, kg.
    index_force, middle_force
        Normal forces of index and middle fingers, N (broadcast).
    gravity
        Gravitational acceleration, m/s².

    Returns
    -------
    numpy.ndarray
        Thumb force in N.

    Examples
    --------
    >>> round(float(tripod_thumb_force(0.1, 1.0, 1.0)), 6)  # 0.980665 + 2·0.866025
    2.712716
    """
    m = _check_mass(mass)
    fingers = np.asarray(index_force, dtype=float) + np.asarray(middle_force, dtype=float)
    return m * float(gravity) + fingers * math.sin(math.pi / 3)


def tripod_equilibrium_error(
    thumb_force: Any, index_force: Any, middle_force: Any, mass: Any, *, gravity: float = STANDARD_GRAVITY
) -> np.ndarray:
    """Measured thumb force minus the eq. 2.17 prediction :func:`tripod_thumb_force`, N (the thesis' "error").

    Parameters
    ----------
    thumb_force, index_force, middle_force
        Measured finger forces, N; arrays broadcast.
    mass
        Mass of the grasped object, kg.
    gravity
        Gravitational acceleration, m/s².

    Examples
    --------
    >>> round(float(tripod_equilibrium_error(3.0, 1.0, 1.0, 0.1)), 6)  # 3 − 2.712716
    0.287284
    """
    return np.asarray(thumb_force, dtype=float) - tripod_thumb_force(mass, index_force, middle_force, gravity=gravity)


@dataclass(frozen=True)
class FingerForceProjections:
    """Result of :func:`finger_force_projections` (eq. 2.18), N.

    Attributes
    ----------
    thumb_x, index_x, middle_x
        ``Ft·cos θc``, ``Fi·cos(30° + θc)``, ``Fm·cos(30° − θc)``.
    thumb_y, index_y, middle_y
        ``Ft·sin θc``, ``Fi·sin(30° + θc)``, ``Fm·sin(30° − θc)``.
    """

    thumb_x: np.ndarray
    index_x: np.ndarray
    middle_x: np.ndarray
    thumb_y: np.ndarray
    index_y: np.ndarray
    middle_y: np.ndarray


def finger_force_projections(thumb_force: Any, index_force: Any, middle_force: Any, pitch: Any) -> FingerForceProjections:
    """Project finger forces on the object's X-Y frontal plane with the pitch angle (eq. 2.18).

    Parameters
    ----------
    thumb_force, index_force, middle_force
        Forces in N (broadcast).
    pitch
        Current absolute pitch angle θc in **radians** (the thesis writes
        degrees: ``30 + θc``).

    Examples
    --------
    >>> p = finger_force_projections(2.0, 1.0, 1.0, 0.0)
    >>> round(float(p.index_x), 6), round(float(p.index_y), 6)
    (0.866025, 0.5)
    """
    theta = np.asarray(pitch, dtype=float)
    ft, fi, fm = (np.asarray(value, dtype=float) for value in (thumb_force, index_force, middle_force))
    return FingerForceProjections(
        thumb_x=ft * np.cos(theta),
        index_x=fi * np.cos(_FINGER_ANGLE + theta),
        middle_x=fm * np.cos(_FINGER_ANGLE - theta),
        thumb_y=ft * np.sin(theta),
        index_y=fi * np.sin(_FINGER_ANGLE + theta),
        middle_y=fm * np.sin(_FINGER_ANGLE - theta),
    )
