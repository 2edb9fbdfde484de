"""``power``: resistor dissipation at the DC operating point vs the package rating.

Ratings are those of thick-film chip resistors (:data:`PACKAGE_RATINGS_W`,
e.g. 0603 = 0.1 W); the package comes from ``[parts] package`` /
``[parts.packages]`` or, when validating a PCB, from the BOM.  A DC design
is evaluated over its whole DC sweep; AC signal power is not included.
"""

from __future__ import annotations

import numpy as np

from circuitlab.checks.context import CheckContext
from circuitlab.checks.finding import Finding
from circuitlab.design.model import PACKAGE_RATINGS_W
from circuitlab.netlist import registry

ID = "power"


def applies(context: CheckContext) -> str | None:
    """Why ``power`` cannot run (needs a resistor), or ``None``.

    Parameters
    ----------
    context : CheckContext
        The design's check context.

    Examples
    --------
    >>> from circuitlab.design import load_design
    >>> applies(CheckContext(load_design("designs/accelerometer_rc"))) is None
    True
    """
    if not any(registry.is_a(f.element, registry.RESISTOR) for f in context.flat.elements):
        return "the design has no resistors"
    return None


def check(context: CheckContext) -> list[Finding]:
    """Resistor dissipation at the DC operating point (over the DC sweep) vs the package rating.

    Parameters
    ----------
    context
        The design's :class:`~circuitlab.checks.context.CheckContext`; the
        limits come from ``[checks.power]`` (defaults in
        :data:`circuitlab.design.CHECK_OPTIONS`).

    Returns
    -------
    list of Finding
        A fail (above the rating) or warning (above ``derating`` of it) per resistor, or one pass.
    """
    derating = context.design.check_options(ID)["derating"]
    op = context.operating_point
    design = context.design
    findings = []
    worst = None
    checked = []
    for flat in op.flat.elements:
        if not registry.is_a(flat.element, registry.RESISTOR):
            continue
        top = flat.path.split(".")[0]
        if top.upper() in design.off_board:
            continue
        a, b = flat.nodes
        va = np.asarray(op.voltage(a)) if a != "0" else 0.0
        vb = np.asarray(op.voltage(b)) if b != "0" else 0.0
        power = float(np.max((va - vb) ** 2 / np.asarray(flat.values["value"], dtype=float)))
        power = 0.0 if power < 1e-15 else power  # round-off of a node at 0 V
        package = design.package_of(top)
        rating = PACKAGE_RATINGS_W[package]
        checked.append(flat.path)
        if worst is None or power / rating > worst[1] / worst[2]:
            worst = (flat.path, power, rating, package)
        if power > derating * rating:
            severity = "fail" if power > rating else "warning"
            findings.append(Finding(
                ID, severity, power * 1e3, rating * 1e3, "mW",
                f"{flat.path} dissipates {power * 1e3:.3g} mW, {power / rating:.0%} of the {rating * 1e3:g} mW "
                f"rating of its {package} package (derate to {derating:.0%}).",
                (flat.path,), margin=1 - power / rating,
                suggestion="use a larger package or a higher resistance",
                details={"package": package, "rating_w": rating, "derating": derating},
            ))
    if not findings and worst is not None:
        name, power, rating, package = worst
        findings.append(Finding(
            ID, "pass", power * 1e3, rating * 1e3, "mW",
            f"The largest DC dissipation, {power * 1e3:.3g} mW in {name} ({package}), is "
            f"{power / rating:.1%} of its rating.", tuple(checked), margin=1 - power / rating,
            details={"worst_element": name, "package": package, "rating_w": rating},
        ))
    return findings
