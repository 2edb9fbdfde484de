"""Tri-axial accelerometer (ADXL330) as an inclinometer: calibration and tilt (thesis §2.3.5).

Per axis ``V_i = S_i·G_i + O_i`` (eq. 2.7-2.8), ``G`` the gravity direction in sensor axes in
``g`` (the axis pointing up reads +1 g), so ``S`` is in V/g; tilt from ``G`` by eq. 2.10-2.15 in
the X-Y-Z or Y-X-Z rotation order (yaw is unobservable).  Why Table 2.2's "V·s²/m" numbers are
V/g, the tilt formulas and their singularities: docs/sensors.md, "Accelerometer".
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import field
from typing import Any, Literal

import numpy as np

from circuitlab.analysis.results_export import dataframe, exact_csv_text, json_safe, write_csv
from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError, warn_numerical

__all__ = [
    "STANDARD_GRAVITY",
    "ORIENTATIONS",
    "ORIENTATION_GRAVITY",
    "THESIS_ROTATIONS",
    "ADXL330_SENSITIVITY_PER_SUPPLY_VOLT",
    "AccelerometerCalibration",
    "Table22Row",
    "TiltAngles",
    "adxl330_nominal",
    "six_position_calibration",
    "table_2_2",
    "pitch_roll",
    "gravity_from_angles",
]

#: Standard gravity, m/s².
STANDARD_GRAVITY = 9.80665
#: Orientation names in the row order of a ``(6, 3)`` readings array: the named
#: sensor axis points up (against gravity) and reads +1 g, or down and reads −1 g.
ORIENTATIONS = ("+x", "-x", "+y", "-y", "+z", "-z")
#: Gravity components ``G`` (in g) seen by the sensor in each orientation, rows in
#: :data:`ORIENTATIONS` order.
ORIENTATION_GRAVITY = np.array(
    [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float
)
ORIENTATION_GRAVITY.setflags(write=False)
#: The thesis' six calibration rotations (§2.3.5) and the orientation they give with
#: eq. 2.10 (``G = [−sin θ, cos θ sin φ, cos θ cos φ]``).
THESIS_ROTATIONS = {
    "phi = 0": "+z",
    "phi = -pi": "-z",
    "theta = pi/2": "-x",
    "theta = -pi/2": "+x",
    "phi = -pi/2": "-y",
    "phi = pi/2": "+y",
}
#: ADXL330 ratiometric sensitivity: 300 mV/g at 3 V, i.e. 0.1 (V/g) per V of supply.
ADXL330_SENSITIVITY_PER_SUPPLY_VOLT = 0.1

Order = Literal["xyz", "yxz"]


def adxl330_nominal(supply: float) -> tuple[float, float]:
    """Nominal ADXL330 ``(sensitivity V/g, zero-g offset V)`` at ``supply`` (ratiometric).

    Parameters
    ----------
    supply
        Supply voltage, 1.8-3.6 V (datasheet range).

    Returns
    -------
    tuple
        ``(0.1·supply V/g, supply/2 V)``.

    Examples
    --------
    >>> adxl330_nominal(3.6)
    (0.36, 1.8)
    """
    supply = float(supply)
    if not (1.8 <= supply <= 3.6):
        raise AnalysisError(f"ADXL330 supply must be within 1.8-3.6 V, got {supply!r} V")
    return (round(ADXL330_SENSITIVITY_PER_SUPPLY_VOLT * supply, 12), supply / 2.0)


@dataclass(frozen=True)
class AccelerometerCalibration:
    """Result of :func:`six_position_calibration`.

    Attributes
    ----------
    sensitivity
        ``S`` per axis (x, y, z), V/g (the unit of thesis Table 2.2's numbers).
    offset
        ``O`` per axis, V.
    sensitivity_matrix
        3×3 ``M`` with ``M[i, j] = (V_i(+j up) − V_i(−j up))/2``, V/g; its
        diagonal is ``sensitivity`` for ``method="pair"``.
    cross_axis_sensitivity
        ``M[i, j]/M[i, i]`` off the diagonal (zero on it): the fraction of an
        acceleration along ``j`` that appears on axis ``i``.
    residuals
        ``readings − (S·G + O)`` in V, shape (6, 3) in :data:`ORIENTATIONS`
        order: what the diagonal model of eq. 2.8 does not explain
        (cross-axis coupling, misalignment, noise).
    readings
        The (6, 3) voltages that were used.
    method
        ``"pair"`` or ``"least_squares"``.
    """

    sensitivity: np.ndarray
    offset: np.ndarray
    sensitivity_matrix: np.ndarray = field(repr=False)
    cross_axis_sensitivity: np.ndarray = field(repr=False)
    residuals: np.ndarray = field(repr=False)
    readings: np.ndarray = field(repr=False)
    method: str = "pair"

    @property
    def sensitivity_v_per_ms2(self) -> np.ndarray:
        """``S`` in V/(m/s²) = V·s²/m (``sensitivity / 9.80665``)."""
        return self.sensitivity / STANDARD_GRAVITY

    @property
    def residuals_g(self) -> np.ndarray:
        """:attr:`residuals` expressed in g of the own axis (``residuals / S``)."""
        return self.residuals / self.sensitivity

    def to_g(self, voltages: Any) -> np.ndarray:
        """Gravity components ``G = (V − O)/S`` in g; ``voltages`` has shape (..., 3)."""
        v = np.asarray(voltages, dtype=float)
        if v.shape[-1:] != (3,):
            raise AnalysisError(f"voltages must have a last axis of length 3 (x, y, z), got shape {v.shape}")
        return (v - self.offset) / self.sensitivity

    def pitch_roll(self, voltages: Any, *, order: Order = "xyz", singular_tolerance: float = 1e-3) -> "TiltAngles":
        """Pitch and roll from output voltages (shape (..., 3)) via :func:`pitch_roll`."""
        g = self.to_g(voltages)
        return pitch_roll(g[..., 0], g[..., 1], g[..., 2], order=order, singular_tolerance=singular_tolerance)

    def _columns(self) -> dict[str, Any]:
        return {"axis": list("xyz"), "sensitivity_V_per_g": self.sensitivity,
                "sensitivity_V_s2_per_m": self.sensitivity_v_per_ms2, "offset_V": self.offset}

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary: the :meth:`to_csv` columns, the sensitivity matrix and the residuals."""
        return json_safe({**self._columns(), "sensitivity_matrix": self.sensitivity_matrix,
                          "cross_axis_sensitivity": self.cross_axis_sensitivity, "residuals": self.residuals})

    def to_csv(self, path: str | os.PathLike[str] | None = None, *,
               inputs: Sequence[str | os.PathLike[str]] = ()) -> str:
        """CSV ``axis,sensitivity_V_per_g,sensitivity_V_s2_per_m,offset_V`` (exact); atomic, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())


def _readings_array(readings: Any) -> np.ndarray:
    if isinstance(readings, Mapping):
        normalized: dict[str, Any] = {}
        for key, value in readings.items():
            name = str(key).strip().lower().replace(" up", "").replace(" ", "")
            if name not in ORIENTATIONS:
                raise AnalysisError(
                    f"unknown orientation {key!r}; expected the six of {ORIENTATIONS} (axis pointing up)"
                )
            if name in normalized:
                raise AnalysisError(f"orientation {name!r} given twice")
            normalized[name] = value
        missing = [name for name in ORIENTATIONS if name not in normalized]
        if missing:
            raise AnalysisError(f"missing orientations {missing}; six-position calibration needs all of {ORIENTATIONS}")
        array = np.array([np.asarray(normalized[name], dtype=float) for name in ORIENTATIONS])
    else:
        array = np.asarray(readings, dtype=float)
    if array.shape != (6, 3):
        raise AnalysisError(
            f"readings must be six orientations x three axes (shape (6, 3) in order {ORIENTATIONS}), got shape {array.shape}"
        )
    if not np.all(np.isfinite(array)):
        raise AnalysisError("readings contain non-finite values")
    return array


def six_position_calibration(
    readings: Mapping[str, Any] | Any, *, method: Literal["pair", "least_squares"] = "pair"
) -> AccelerometerCalibration:
    """Sensitivity and offset per axis from six static orientations (thesis §2.3.5).

    Parameters
    ----------
    readings
        Mean output voltages (x, y, z) in each orientation: either a mapping
        with the keys ``"+x", "-x", "+y", "-y", "+z", "-z"`` (case-insensitive,
        ``"+X up"`` accepted), where ``"+x"`` means the sensor's +X axis
        points up (reads +1 g), or a ``(6, 3)`` array with rows in that order
        (:data:`ORIENTATIONS`).  The thesis' rotations map to these as in
        :data:`THESIS_ROTATIONS`.
    method
        ``"pair"`` (default): ``S_i = (V_i(+i) − V_i(−i))/2`` and
        ``O_i = (V_i(+i) + V_i(−i))/2`` from the two orientations where axis
        ``i`` is vertical.  ``"least_squares"``: ``S_i, O_i`` fitted to all
        six readings of axis ``i`` (same ``S``; ``O_i`` is the mean of the
        six readings, which also averages the four horizontal ones).

    Warns
    -----
    NumericalWarning
        If a sensitivity comes out ≤ 0 (orientations swapped, or an axis
        mounted inverted).

    Examples
    --------
    >>> import numpy as np
    >>> s, o = np.array([0.284, 0.283, 0.280]), np.array([1.585, 1.626, 1.598])
    >>> cal = six_position_calibration(ORIENTATION_GRAVITY * s + o)
    >>> np.round(cal.sensitivity, 6).tolist(), np.round(cal.offset, 6).tolist()
    ([0.284, 0.283, 0.28], [1.585, 1.626, 1.598])
    """
    if method not in ("pair", "least_squares"):
        raise AnalysisError(f"unknown method {method!r}; expected 'pair' or 'least_squares'")
    v = _readings_array(readings)
    plus, minus = v[0::2], v[1::2]  # rows: +x, +y, +z / -x, -y, -z ; columns: axes
    sensitivity_matrix = 0.5 * (plus - minus).T  # M[i, j]: axis i, acceleration along j
    sensitivity = np.diag(sensitivity_matrix).copy()
    if method == "pair":
        offset = 0.5 * np.diag(plus + minus).copy()
    else:
        offset = v.mean(axis=0)  # the six G_i sum to zero, so LS offset = mean, LS slope = pair slope
    if np.any(sensitivity <= 0.0):
        bad = [axis for axis, s in zip("xyz", sensitivity) if s <= 0.0]
        warn_numerical(
            f"six-position calibration gives sensitivity <= 0 on axis {', '.join(bad)} because the reading "
            "with that axis up is not above the one with it down (orientations swapped or axis inverted)"
        )
    with np.errstate(divide="ignore", invalid="ignore"):
        cross = sensitivity_matrix / sensitivity[:, None]
    np.fill_diagonal(cross, 0.0)
    residuals = v - (ORIENTATION_GRAVITY * sensitivity + offset)
    return AccelerometerCalibration(
        sensitivity=sensitivity,
        offset=offset,
        sensitivity_matrix=sensitivity_matrix,
        cross_axis_sensitivity=cross,
        residuals=residuals,
        readings=v,
        method=method,
    )


@dataclass(frozen=True)
class Table22Row:
    """One row of thesis Table 2.2 (accelerometer calibration), as published.

    ``sensitivity`` holds the printed numbers, which are V/g although the
    table labels them V·s²/m (see the module docstring); ``supply`` is the
    accelerometer supply stated in the table's footnote.
    """

    object: str
    supply: float
    sensitivity: tuple[float, float, float]
    offset: tuple[float, float, float]

    @property
    def sensitivity_v_per_ms2(self) -> tuple[float, float, float]:
        """The sensitivities converted to V·s²/m (``/ 9.80665``)."""
        return tuple(s / STANDARD_GRAVITY for s in self.sensitivity)  # type: ignore[return-value]


def table_2_2() -> tuple[Table22Row, ...]:
    """Rows of thesis Table 2.2 "Results of the calibration of all the fabricated instrumented objects".

    Examples
    --------
    >>> [row.sensitivity[0] for row in table_2_2()]
    [0.284, 0.175, 0.349]
    """
    return (
        Table22Row("tripod grasp object (human hand)", 3.6, (0.284, 0.283, 0.280), (1.585, 1.626, 1.598)),
        Table22Row("tripod grasp object (robotic hands)", 1.8, (0.175, 0.174, 0.181), (0.890, 0.887, 0.958)),
        Table22Row("bipod grasp object", 3.6, (0.349, 0.348, 0.343), (1.668, 1.676, 1.692)),
    )


@dataclass(frozen=True)
class TiltAngles:
    """Result of :func:`pitch_roll`.

    Attributes
    ----------
    pitch
        θ in rad (rotation about Y).
    roll
        φ in rad (rotation about X).
    singular
        Boolean mask: where the angle that the order cannot resolve (roll for
        ``"xyz"``, pitch for ``"yxz"``) is undefined — its value there is
        arbitrary — or where the gravity vector is zero (both undefined).
    order
        ``"xyz"`` or ``"yxz"``.
    """

    pitch: np.ndarray
    roll: np.ndarray
    singular: np.ndarray
    order: str

    @property
    def pitch_degrees(self) -> np.ndarray:
        """Pitch θ in degrees."""
        return np.degrees(self.pitch)

    @property
    def roll_degrees(self) -> np.ndarray:
        """Roll φ in degrees."""
        return np.degrees(self.roll)


def pitch_roll(
    ax: Any,
    ay: Any,
    az: Any,
    *,
    order: Order = "xyz",
    singular_tolerance: float = 1e-3,
    four_quadrant: bool = True,
) -> TiltAngles:
    """Pitch and roll from static gravity components (thesis eq. 2.10-2.15).

    Parameters
    ----------
    ax, ay, az
        Gravity components along the sensor axes (any common unit: g, m/s²,
        or calibrated ``G``); broadcast against each other.
    order
        ``"xyz"``: ``φ = atan(Gy/Gz)``, ``θ = atan(−Gx/√(Gy² + Gz²))``
        (eq. 2.11-2.12), singular at ``θ = ±π/2``.  ``"yxz"``:
        ``θ = atan(−Gx/Gz)``, ``φ = atan(Gy/√(Gx² + Gz²))`` (eq. 2.14-2.15),
        singular at ``φ = ±π/2``.
    singular_tolerance
        A sample is singular when the denominator of the unresolvable angle
        (``√(Gy² + Gz²)`` for ``"xyz"``, ``√(Gx² + Gz²)`` for ``"yxz"``) is at
        most ``singular_tolerance·|G|``, i.e. within ``asin``-distance
        ``singular_tolerance`` rad (default 1e-3 rad = 0.057°) of the
        singularity.  Near it the error of that angle grows as
        ``noise/(|G|·cos)``.
    four_quadrant
        ``True`` (default): the ``atan`` whose denominator can be negative
        (``Gz`` in eq. 2.11 and 2.14) is taken with ``arctan2``, giving
        roll (``"xyz"``) or pitch (``"yxz"``) over (−π, π].  The thesis
        reports roll angles of 95° and more (Fig. 2.26b), so it must have
        used the four-quadrant form.  ``False``: the principal value
        ``arctan(Gy/Gz)`` exactly as printed, within (−π/2, π/2).

    Returns
    -------
    TiltAngles
        Angles in radians.  Yaw is not returned: it does not change ``G`` and
        is unobservable from an accelerometer.

    Warns
    -----
    NumericalWarning
        When any sample is singular (the mask says which).

    Examples
    --------
    >>> import numpy as np
    >>> angles = pitch_roll(-np.sin(0.3), np.cos(0.3) * np.sin(0.5), np.cos(0.3) * np.cos(0.5))
    >>> round(float(angles.pitch), 12), round(float(angles.roll), 12), bool(angles.singular)
    (0.3, 0.5, False)
    """
    if order not in ("xyz", "yxz"):
        raise AnalysisError(f"unknown rotation order {order!r}; expected 'xyz' or 'yxz'")
    if not (math.isfinite(singular_tolerance) and 0.0 <= singular_tolerance < 1.0):
        raise AnalysisError(f"singular_tolerance must be in [0, 1), got {singular_tolerance!r}")
    gx, gy, gz = np.broadcast_arrays(*(np.asarray(value, dtype=float) for value in (ax, ay, az)))
    if not (np.all(np.isfinite(gx)) and np.all(np.isfinite(gy)) and np.all(np.isfinite(gz))):
        raise AnalysisError("gravity components contain non-finite values")
    magnitude = np.sqrt(gx**2 + gy**2 + gz**2)
    if order == "xyz":
        denominator = np.hypot(gy, gz)
        pitch = np.arctan2(-gx, denominator)  # == arctan(-Gx/sqrt(Gy²+Gz²)), denominator >= 0
        if four_quadrant:
            roll = np.arctan2(gy, gz)
        else:
            with np.errstate(divide="ignore", invalid="ignore"):
                roll = np.arctan(gy / gz)
        lost = "roll"
        where = "pitch = ±90°"
        other = "yxz"
    else:
        denominator = np.hypot(gx, gz)
        roll = np.arctan2(gy, denominator)
        if four_quadrant:
            pitch = np.arctan2(-gx, gz)
        else:
            with np.errstate(divide="ignore", invalid="ignore"):
                pitch = np.arctan(-gx / gz)
        lost = "pitch"
        where = "roll = ±90°"
        other = "xyz"
    zero = magnitude == 0.0
    singular = (denominator <= singular_tolerance * magnitude) | zero
    count = int(np.count_nonzero(singular))
    if count:
        if np.any(zero):
            warn_numerical(
                f"pitch and roll undefined at {int(np.count_nonzero(zero))} of {singular.size} samples because the "
                "gravity vector is zero (free fall or missing data)"
            )
        if count > np.count_nonzero(zero):
            warn_numerical(
                f"{lost} undefined at {count - int(np.count_nonzero(zero))} of {singular.size} samples because they "
                f"are within {singular_tolerance:g} rad of the {order.upper()} singularity {where}; "
                f"the returned {lost} there is arbitrary (see the singular mask; order='{other}' is regular there)"
            )
    return TiltAngles(pitch=pitch, roll=roll, singular=singular, order=order)


def gravity_from_angles(pitch: Any, roll: Any, *, order: Order = "xyz") -> np.ndarray:
    """Gravity direction ``G`` in sensor axes (in g), shape ``(..., 3)``, for pitch θ and roll φ (eq. 2.10, 2.13).

    Parameters
    ----------
    pitch, roll
        Angles in radians; broadcast against each other.
    order
        Rotation order ``"xyz"`` (eq. 2.10) or ``"yxz"`` (eq. 2.13), as for :func:`pitch_roll`.

    Examples
    --------
    Level, gravity is along +z; pitched by 90°, along -x:

    >>> gravity_from_angles(0.0, 0.0) + 0.0, np.round(gravity_from_angles(np.pi / 2, 0.0), 12) + 0.0
    (array([0., 0., 1.]), array([-1.,  0.,  0.]))
    """
    theta, phi = np.broadcast_arrays(np.asarray(pitch, dtype=float), np.asarray(roll, dtype=float))
    if order == "xyz":
        components = (-np.sin(theta), np.cos(theta) * np.sin(phi), np.cos(theta) * np.cos(phi))
    elif order == "yxz":
        components = (-np.sin(theta) * np.cos(phi), np.sin(phi), np.cos(theta) * np.cos(phi))
    else:
        raise AnalysisError(f"unknown rotation order {order!r}; expected 'xyz' or 'yxz'")
    return np.stack(components, axis=-1)
