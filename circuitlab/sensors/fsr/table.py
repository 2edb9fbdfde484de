"""Thesis Table 2.2.1 (static calibration of the instrumented objects) and its recomputation.

:func:`table_2_2_1` returns the published rows (:class:`FsrCalibrationRow`);
:func:`table_2_2_1_agreement` recomputes each row's ``S_mean`` and ``Vout`` at
the ends of the force range (:class:`TableAgreement`).
"""

from __future__ import annotations

import numpy as np

from circuitlab.data_classes import dataclass
from circuitlab.sensors.fsr.law import DEFAULT_RW, TABLE_2_2_1_FORCE_RANGE, FsrParameters

__all__ = [
    "FsrCalibrationRow",
    "TableAgreement",
    "table_2_2_1",
    "table_2_2_1_agreement",
]


@dataclass(frozen=True)
class FsrCalibrationRow:
    """One row of thesis Table 2.2.1 (range 0.2-8 N), as published."""

    object: str
    sensor: str
    a: float
    b: float
    c: float
    d: float
    r_squared: float
    rmse: float
    s_mean: float

    def parameters(self, *, rw: float = DEFAULT_RW) -> FsrParameters:
        """The row's (a, b, c, d) as :class:`FsrParameters`."""
        return FsrParameters(self.a, self.b, self.c, self.d, rw=rw)


_TABLE_2_2_1 = (
    ("tripod (human)", "thumb", -1.585, 4.267, -8542.0, -3.722, 0.9979, 0.0648, -0.37),
    ("tripod (human)", "index", -0.962, 4.211, -10760.0, -3.834, 0.9965, 0.064, -0.32),
    ("tripod (human)", "middle", -1.093, 3.725, -8591.0, -4.077, 0.999, 0.038, -0.40),
    ("tripod (robotic)", "thumb", 1.591, 2.5, 8155.0, -0.242, 0.9992, 0.0415, -0.37),
    ("tripod (robotic)", "index", 1.539, 1.538, 14110.0, 2.502, 0.9992, 0.0174, -0.17),
    ("tripod (robotic)", "middle", 1.528, 2.846, 4258.0, -1.941, 0.9937, 0.0693, -0.23),
    ("bipod", "thumb", 1.343, 1.692, 14250.0, 2.566, 0.9964, 0.0474, -0.22),
    ("bipod", "index", -2.691, 4.917, -5426.0, -3.901, 0.9991, 0.0335, -0.27),
)


def table_2_2_1() -> tuple[FsrCalibrationRow, ...]:
    """Rows of thesis Table 2.2.1 "Results of static calibration of all the instrumented objects".

    Published reference data (a, b, c, d, R², RMSE in V, S_mean in V/N),
    fitted by the thesis over 0.2-8 N with ``Rw = 2.2 kΩ``.

    Examples
    --------
    >>> rows = table_2_2_1()
    >>> len(rows), rows[0].sensor, rows[0].s_mean
    (8, 'thumb', -0.37)
    """
    return tuple(FsrCalibrationRow(*row) for row in _TABLE_2_2_1)


@dataclass(frozen=True)
class TableAgreement:
    """Recomputed figures of one Table 2.2.1 row (see :func:`table_2_2_1_agreement`).

    Attributes
    ----------
    row
        The published row.
    s_mean
        ``S_mean`` recomputed from the row's (a, b, c, d), V/N.
    absolute_error, relative_error
        ``s_mean − row.s_mean`` and that divided by ``|row.s_mean|``.
    vout_low, vout_high
        ``Vout`` at the ends of the force range, V.
    falls_with_force
        ``dVout/dF < 0`` on a dense grid over the range.
    vout_low_in_band
        ``3.7 <= Vout(F_low) <= 3.9`` V (the band expected with Rw = 2.2 kΩ, read strictly).
    physical
        The row's parameters with ``a < 0`` (the mirror of rows with a > 0).
    """

    row: FsrCalibrationRow
    s_mean: float
    absolute_error: float
    relative_error: float
    vout_low: float
    vout_high: float
    falls_with_force: bool
    vout_low_in_band: bool
    physical: FsrParameters


def table_2_2_1_agreement(
    *, rw: float = DEFAULT_RW, force_range: tuple[float, float] = TABLE_2_2_1_FORCE_RANGE
) -> tuple[TableAgreement, ...]:
    """Recompute ``S_mean`` and ``Vout`` at the range ends for every row of Table 2.2.1, in table order.

    Three rows agree within the table's rounding, the others are 2.7-34 % off, and no definition of
    ``S_mean`` reproduces them all (docs/sensors.md, "Table 2.2.1 recomputed").

    Parameters
    ----------
    rw
        Bridge resistance in Ω (default 2.2 kΩ, the thesis value).
    force_range
        ``(F_low, F_high)`` in N (default 0.2-8 N).
    """
    rows = []
    low, high = force_range
    grid = np.geomspace(low, high, 2001)
    for row in table_2_2_1():
        params = row.parameters(rw=rw)
        s_mean = params.s_mean(force_range)
        ends = params.vout(np.array([low, high]))
        rows.append(
            TableAgreement(
                row=row,
                s_mean=s_mean,
                absolute_error=s_mean - row.s_mean,
                relative_error=(s_mean - row.s_mean) / abs(row.s_mean),
                vout_low=float(ends[0]),
                vout_high=float(ends[1]),
                falls_with_force=bool(np.all(params.sensitivity(grid) < 0.0)),
                vout_low_in_band=bool(3.7 <= ends[0] <= 3.9),
                physical=params.physical(),
            )
        )
    return tuple(rows)
