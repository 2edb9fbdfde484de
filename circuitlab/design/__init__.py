"""Designs: a SPICE netlist plus ``design.toml`` (io, specification, tolerances, parts, checks).

>>> from circuitlab.design import load_design
>>> design = load_design("designs/slip_stage")            # doctest: +SKIP
>>> design.evaluate_spec()["fc1_hz"].formula_value        # doctest: +SKIP
1061.032953945969
"""

from circuitlab.design.model import (
    CHECK_IDS,
    CHECK_OPTIONS,
    PACKAGE_RATINGS_W,
    ChecksConfig,
    Design,
    FsrPart,
    IoSpec,
    Measure,
    Parts,
    Spec,
    Target,
    Tolerance,
    ToleranceRule,
)
from circuitlab.design.schema import DESIGN_FILE, load_design, parse_tc, parse_tolerance

__all__ = [
    "load_design",
    "parse_tolerance",
    "parse_tc",
    "DESIGN_FILE",
    "Design",
    "IoSpec",
    "Spec",
    "Target",
    "Measure",
    "Tolerance",
    "ToleranceRule",
    "Parts",
    "FsrPart",
    "ChecksConfig",
    "CHECK_IDS",
    "CHECK_OPTIONS",
    "PACKAGE_RATINGS_W",
]
