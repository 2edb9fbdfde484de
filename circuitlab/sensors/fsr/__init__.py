"""Force-sensing resistor (FSR) models: power law, output law, calibration fit.

The thesis (R. A. Romeo, 2017, §2.3.2-2.3.3) models an Interlink FSR 400/402 as

.. math:: R_{FSR}(F) = 10^{a \\log_{10} F + b}            \\qquad (2.1)

(``F`` in N, ``R`` in Ω) read out by a Wheatstone bridge whose other three
arms are ``Rw`` (2.2 kΩ) followed by a differential amplifier (gain 2):

.. math:: V_{out}(F) = \\frac{c}{R_w + R_{FSR}(F)} - d      \\qquad (2.2)

This module provides

* the two laws, vectorized: :func:`fsr_resistance`, :func:`fsr_output`,
  :func:`fsr_sensitivity`, :func:`mean_sensitivity`, and the
  :class:`FsrParameters` value object;
* :func:`fit_calibration`: least-squares fit of ``(a, b, c, d)`` with R²,
  RMSE, mean sensitivity ``S_mean``, covariance, correlation and an
  identifiability diagnosis (:class:`FsrFit`);
* :func:`table_2_2_1`: the published calibration table, and
  :func:`table_2_2_1_agreement`, which recomputes its ``S_mean`` column;
* :func:`hysteresis` / :func:`hysteresis_percent` from load/unload branches;
* :func:`derive_bridge_constants` (sympy), :func:`bridge_constants` and
  :func:`implied_bridge`: ``c`` and ``d`` from the circuit and back;
* :func:`fsr_current_density` against the 1 mA/cm² limit of the datasheet.

The exact non-identifiability of the output law
-------------------------------------------------
For any ``Rw > 0`` the identity

.. math:: \\frac{c}{R_w + R} = \\frac{c}{R_w} - \\frac{c}{R_w + R_w^2/R}

shows that ``(a, b, c, d)`` and its *mirror*
``(-a, 2 log10(Rw) - b, -c, d - c/Rw)`` give **identical** ``Vout(F)`` for
every force: the mirror replaces the FSR by the fictitious resistance
``Rw²/R_FSR``, which rises with force.  The sign of ``a`` (whether the
resistance falls or rises with force) therefore cannot be identified from
``Vout(F)`` alone, whatever the data.  This is why five of the eight rows
of Table 2.2.1 have ``a < 0`` and three have ``a > 0`` with equally good
fits: the ``a > 0`` rows are the mirrors of physically meaningful
``a < 0`` parameter sets (see :meth:`FsrParameters.mirrored` and
:meth:`FsrParameters.physical`).  Only the prior knowledge that an FSR's
resistance falls with force (``constrain_a_negative=True``) resolves it.
Within one sign the model can still be locally ill-conditioned, e.g. when
``R_FSR >> Rw`` over the whole range (then ``c/(Rw + R) ≈ c·10^-b·F^-a`` and
``b`` and ``c`` merge into one parameter); :func:`fit_calibration` reports
the condition number and the parameter correlations for that.

Definition of ``S_mean``
------------------------
``S_mean`` is the mean of the local sensitivity ``dVout/dF`` over the force
range ``[F_low, F_high]`` (uniform weight in force), which by the fundamental
theorem of calculus equals the secant slope
``(Vout(F_high) - Vout(F_low)) / (F_high - F_low)``.  The thesis does not
state its definition; Table 2.2.1 is fitted over 0.2-8 N, so the table is
compared over that range (see :func:`table_2_2_1_agreement` for how well the
published column is reproduced: three of eight rows within the rounding of
the published figures, one 2.7 % off, three 7-8 % off and one 34 % off).

Package layout (one module per concept; imports only from ``law``)
--------------------------------------------------------------------
:mod:`~circuitlab.sensors.fsr.law`
    the two laws, sensitivity, mirror, :class:`FsrParameters`;
:mod:`~circuitlab.sensors.fsr.fitting`
    :func:`fit_calibration` and :class:`FsrFit`;
:mod:`~circuitlab.sensors.fsr.table`
    Table 2.2.1 and its agreement;
:mod:`~circuitlab.sensors.fsr.hysteresis`
    load/unload hysteresis;
:mod:`~circuitlab.sensors.fsr.bridge`
    bridge constants (sympy), inferred bridge, current density.

Every public name is importable from ``circuitlab.sensors.fsr``.

Examples
--------
The mirror gives the same output at every force:

>>> from circuitlab.sensors.fsr import FsrParameters
>>> row = FsrParameters(-1.585, 4.267, -8542.0, -3.722)
>>> force = [0.2, 1.0, 8.0]
>>> bool(abs(row.vout(force) - row.mirrored().vout(force)).max() < 1e-12)
True
"""

from circuitlab.sensors.fsr.law import (
    DEFAULT_RW,
    TABLE_2_2_1_FORCE_RANGE,
    FsrParameters,
    fsr_resistance,
    fsr_output,
    fsr_sensitivity,
    mean_sensitivity,
    mirror_parameters,
)
from circuitlab.sensors.fsr.fitting import (
    FsrFit,
    fit_calibration,
)
from circuitlab.sensors.fsr.table import (
    FsrCalibrationRow,
    TableAgreement,
    table_2_2_1,
    table_2_2_1_agreement,
)
from circuitlab.sensors.fsr.hysteresis import (
    HysteresisResult,
    hysteresis,
    hysteresis_percent,
)
from circuitlab.sensors.fsr.bridge import (
    FSR400_ACTIVE_DIAMETER_M,
    FSR402_ACTIVE_DIAMETER_M,
    FSR400_ACTIVE_AREA_M2,
    FSR402_ACTIVE_AREA_M2,
    FSR_MAX_CURRENT_DENSITY_MA_PER_CM2,
    BridgeDerivation,
    BridgeInference,
    derive_bridge_constants,
    bridge_constants,
    bridge_output,
    implied_bridge,
    fsr_current_density,
    Topology,  # the type alias of the topology= options, importable as before
)

__all__ = [
    "DEFAULT_RW",
    "TABLE_2_2_1_FORCE_RANGE",
    "FSR400_ACTIVE_DIAMETER_M",
    "FSR402_ACTIVE_DIAMETER_M",
    "FSR400_ACTIVE_AREA_M2",
    "FSR402_ACTIVE_AREA_M2",
    "FSR_MAX_CURRENT_DENSITY_MA_PER_CM2",
    "FsrParameters",
    "FsrFit",
    "FsrCalibrationRow",
    "TableAgreement",
    "HysteresisResult",
    "BridgeDerivation",
    "BridgeInference",
    "fsr_resistance",
    "fsr_output",
    "fsr_sensitivity",
    "mean_sensitivity",
    "mirror_parameters",
    "fit_calibration",
    "table_2_2_1",
    "table_2_2_1_agreement",
    "hysteresis",
    "hysteresis_percent",
    "derive_bridge_constants",
    "bridge_constants",
    "bridge_output",
    "implied_bridge",
    "fsr_current_density",
]
