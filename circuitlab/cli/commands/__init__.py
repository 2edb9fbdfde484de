"""One module per sub-command (see :mod:`circuitlab.cli`)."""
