"""``e-series``: component values that are not in the E-series the design declares ([series])."""

from __future__ import annotations

import numpy as np

from circuitlab.checks.context import CheckContext
from circuitlab.checks.finding import Finding
from circuitlab.values import format_spice, in_series, nearest_in_series
from circuitlab.netlist import registry

ID = "e-series"


def applies(context: CheckContext) -> str | None:
    """Why ``e-series`` cannot run (needs a [series] table), or ``None``.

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
    if not context.design.series:
        return "no [series] declared"
    return None


def _checked(context: CheckContext):
    design = context.design
    off_board = design.off_board
    channels = context.channels
    for flat in context.flat.elements:
        # inside subcircuits only a channel's own parts are bought (X3.R2), not a model's internals
        inside = "." in flat.path and not any(c.owns(flat.path) for c in channels)
        if not registry.is_passive(flat.element) or inside or flat.path.upper() in off_board:
            continue
        series = design.series_of(flat.path) if "." not in flat.path else (
            design.series.get(flat.path.upper()) or design.series.get(flat.element.letter))
        value = context.value_of(flat)
        if series is None or value is None or np.ndim(value):
            continue
        yield flat.path, float(value), series


def check(context: CheckContext) -> list[Finding]:
    """Component values that are not members of the E-series declared for them in ``[series]``.

    Parameters
    ----------
    context
        The design's :class:`~circuitlab.checks.context.CheckContext`; the
        limits come from ``[checks.e-series]`` (defaults in
        :data:`circuitlab.design.CHECK_OPTIONS`).

    Returns
    -------
    list of Finding
        A warning per value outside its series (with the nearest member), or one pass.
    """
    rtol = context.design.check_options(ID)["rtol"]
    findings = []
    checked = []
    for name, value, series in _checked(context):
        checked.append(name)
        if value > 0 and in_series(value, series, rtol=rtol):
            continue
        nearest = nearest_in_series(value, series) if value > 0 else float("nan")
        error = value / nearest - 1 if value > 0 else float("nan")
        findings.append(Finding(
            ID, "warning", value, nearest, "",
            f"{name} = {format_spice(value)} is not an {series} value (nearest {format_spice(nearest)}, "
            f"{100 * error:+.1f} %), so it cannot be bought as specified.",
            (name,), suggestion=f"use {format_spice(nearest)} or declare a finer series for {name} in [series]",
            details={"series": series, "nearest": nearest, "relative_error": error},
        ))
    if not findings and checked:
        findings.append(Finding(ID, "pass", None, None, "",
                                f"All {len(checked)} checked values are in their declared series "
                                f"({', '.join(f'{k} {v}' for k, v in context.design.series.items())}).",
                                tuple(checked)))
    return findings
