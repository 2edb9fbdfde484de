"""Part models shipped with circuitlab: op-amps, diodes."""
