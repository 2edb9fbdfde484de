"""``stability``: natural frequencies of the linear view in the right half-plane, or barely damped.

The natural frequencies are the roots of ``det(G + s C)`` of the linear view (rectifier diodes
opened, op-amps with their real models; :mod:`circuitlab.analysis.stability`).  A root with a
positive real part fails: the circuit oscillates or latches, and its AC response, which the other
checks read, describes no steady state (a Sallen-Key low-pass with a gain of 4 has
``Q = 1/(3 - K) = -1``).  A root whose damping ratio ``-Re(s)/|s|`` is below
``min_damping_ratio`` (0.05 by default, ``Q`` above 10) is a warning: component tolerances move it
across the axis.
"""

from __future__ import annotations

import math

from circuitlab.checks.context import CheckContext, format_hz
from circuitlab.checks.finding import Finding

ID = "stability"


def applies(context: CheckContext) -> str | None:
    """Why ``stability`` cannot run (needs a capacitor, an inductor or an op-amp model), or ``None``.

    Parameters
    ----------
    context : CheckContext
        The design's check context.

    Examples
    --------
    >>> from circuitlab.design import load_design
    >>> applies(CheckContext(load_design("designs/slip_stage"))) is None
    True
    """
    from circuitlab.netlist import registry

    if not any(registry.is_a(flat.element, registry.CAPACITOR, registry.INDUCTOR, registry.OPAMP)
               for flat in context.flat.elements):
        return "the design has no capacitors, inductors or op-amps (no dynamics)"
    return None


def check(context: CheckContext) -> list[Finding]:
    """One finding on the natural frequencies of the design's linear view.

    Parameters
    ----------
    context
        The design's :class:`~circuitlab.checks.context.CheckContext`; the limit comes from
        ``[checks.stability]`` (defaults in :data:`circuitlab.design.CHECK_OPTIONS`).

    Returns
    -------
    list of Finding
        Fail when a natural frequency lies in the right half-plane, warning when the least damped
        one has a damping ratio below ``min_damping_ratio``, else pass; ``measured`` is that
        smallest damping ratio.
    """
    from circuitlab.analysis.stability import natural_frequencies

    limit = context.design.check_options(ID)["min_damping_ratio"]
    result = natural_frequencies(context.flat)
    zeta = result.min_damping_ratio
    least = _least_damped(result.poles)
    details = {"poles_hz": [[p.real / (2 * math.pi), p.imag / (2 * math.pi)] for p in result.poles],
               "min_damping_ratio": zeta if math.isfinite(zeta) else None}
    measured = zeta if math.isfinite(zeta) else None
    if not result.is_stable:
        unstable = result.unstable
        frequency = abs(unstable[0]) / (2 * math.pi)
        text = (f"{len(unstable)} natural frequenc{'y' if len(unstable) == 1 else 'ies'} of the circuit lie in "
                f"the right half-plane (the first at {format_hz(frequency)}, growing as "
                f"exp({unstable[0].real:.4g} t)): it oscillates or latches at a rail, and its AC response "
                "describes no steady state.")
        return [Finding(ID, "fail", measured, limit, "", text, margin=zeta - limit if measured is not None else None,
                        suggestion="reduce the positive feedback (a Sallen-Key needs a gain below 3)",
                        details=details)]
    if least is not None and zeta < limit:
        frequency = abs(least) / (2 * math.pi)
        text = (f"The least damped natural frequency, {format_hz(frequency)}, has a damping ratio of {zeta:.3g} "
                f"(Q = {1 / (2 * zeta) if zeta > 0 else math.inf:.3g}), below {limit:g}: component tolerances can "
                "move it across the axis, and the response rings.")
        return [Finding(ID, "warning", measured, limit, "", text, margin=zeta - limit,
                        suggestion="lower the Q of the stage (its gain, or the ratio of its capacitors)",
                        details=details)]
    text = (f"All {len(result.poles)} natural frequencies lie in the left half-plane"
            + (f" (least damping ratio {zeta:.3g})." if measured is not None else "."))
    return [Finding(ID, "pass", measured, limit, "", text,
                    margin=zeta - limit if measured is not None else None, details=details)]


def _least_damped(poles):
    nonzero = [p for p in poles if abs(p) > 0]
    return min(nonzero, key=lambda p: -p.real / abs(p)) if nonzero else None
