"""Sensor models of the thesis' tactile and slip front ends.

Two modules, imported on use (this package imports nothing at load time):

:mod:`circuitlab.sensors.fsr`
    Force-sensing resistor (Interlink FSR 400/402): power law
    ``R_FSR = 10**(a*log10(F) + b)`` (eq. 2.1), bridge + differential-amplifier
    output law ``Vout = c/(Rw + R_FSR) - d`` (eq. 2.2), calibration fit with
    R², RMSE, mean sensitivity, parameter correlation and an identifiability
    diagnosis, the published calibration table 2.2.1, hysteresis from
    load/unload cycles, ``c`` and ``d`` derived symbolically from the
    Wheatstone bridge, and the current-density limit of the sensor.

:mod:`circuitlab.sensors.accelerometer`
    ADXL330 as an inclinometer: ``V = S*G + O`` per axis (eq. 2.7-2.8),
    six-position calibration, the published calibration table 2.2, and pitch
    and roll for the X-Y-Z and Y-X-Z rotation orders (eq. 2.10-2.15) with
    their singularities reported.

:mod:`circuitlab.sensors.grasp`
    Tripod-grasp equilibrium (eq. 2.17) and the pitch projection of the
    finger forces (eq. 2.18).
"""
