"""Monte Carlo yield of every ``[spec]`` target of a design, for the report.

Each target is sampled with the definition it is measured with: a corner,
gain, pole pair, damping or DC target through its Monte Carlo metric
(:func:`circuitlab.tolerance.spec_limits.spec_for_metric` rebuilds the
metric with the target's definition, and the nominal sample must equal the
target's own nominal measurement), any other target with a closed form
through its formula evaluated on the sampled part values.  Every target uses
the same draws: the samples depend only on the seed and the sample index, so
sample ``k`` is the same board in every row.  A target that can be neither
measured per sample nor computed from a formula is listed with the reason.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from circuitlab.data_classes import dataclass
from circuitlab.netlist import registry

__all__ = ["TargetYield", "spec_yields"]


@dataclass(frozen=True)
class TargetYield:
    """Monte Carlo yield of one specification target.

    Attributes
    ----------
    name
        The target's key in ``[spec]``.
    unit
        Unit of :attr:`samples` (a V/V gain target is sampled in dB).
    how
        One line: the metric definition or the formula sampled.
    samples
        One value per sample (``None`` when the target was not sampled).
    nominal
        Value of the nominal design.
    lower, upper
        Limits in :attr:`unit` (``None``: unbounded).
    outcome
        :class:`~circuitlab.tolerance.yield_.YieldResult` (``None`` when not sampled).
    result
        The :class:`~circuitlab.tolerance.montecarlo.MonteCarloResult` of a
        metric target (``None`` for a formula), for scatter plots.
    note
        Why the target was not sampled, or what was changed.
    location
        ``design.toml:LINE`` of the target when its measurement was sampled.
    """

    name: str
    unit: str
    how: str
    samples: np.ndarray | None
    nominal: float | None
    lower: float | None
    upper: float | None
    outcome: Any = None
    result: Any = None
    note: str = ""
    location: str = ""


def _metric_for(target: Any) -> tuple[Any, dict[str, float]] | None:
    """The Monte Carlo metric of a target's measurement and the ``at`` settings, or ``None``."""
    from circuitlab.tolerance.metrics import F0, DcOutput, F3db, GainDb, Zeta

    measure = target.measure
    if measure is None:
        return None
    options = measure.options
    if measure.kind == "corner":
        return F3db(measure.node, edge="first" if options.get("edge", "low") == "low" else "last"), {}
    if measure.kind in ("gain", "gain_db"):
        return GainDb(measure.node, frequency=float(options["at_hz"])), {}
    if measure.kind == "pole" and options.get("pole") != "real":
        return F0(measure.node), {}
    if measure.kind == "zeta":
        return Zeta(measure.node), {}
    if measure.kind == "dc":
        return DcOutput(measure.node), {str(k): float(v) for k, v in dict(options.get("values", {})).items()}
    return None


def _tolerances(design: Any) -> Any:
    from circuitlab.tolerance.designs import design_tolerances

    circuit = design.linear_circuit()
    passive = {element.name.upper() for element in circuit.elements if registry.is_passive(element)}
    others = [element.name for element in design.circuit.elements] + [name for name, _ in design.circuit.params]
    return design_tolerances(design, skip=frozenset(n.upper() for n in others if n.upper() not in passive))


def _from_metric(design: Any, target: Any, tolerances: Any, samples: int, seed: int) -> TargetYield | str:
    from circuitlab.tolerance.montecarlo import monte_carlo
    from circuitlab.tolerance.spec_limits import spec_for_metric

    found = _metric_for(target)
    if found is None:
        return f"no Monte Carlo metric measures a {target.measure.kind!r} target"
    metric, at = found
    match = spec_for_metric(design, metric, at=at, edge_given=True)
    limit = match.limit
    if limit is None or limit.name != target.name:
        reason = " ".join(match.skipped) or (f"its metric is judged against [spec.{limit.name}]" if limit else
                                               "no metric definition matches it")
        return reason
    circuit = design.linear_circuit()
    if at:
        circuit = circuit.with_values(at)
    result = monte_carlo(circuit, tolerances, limit.metric, n=samples, seed=seed, ideal_opamps=limit.ideal_opamps,
                         limits=(limit.lower, limit.upper), keep_values=True)
    mismatch = limit.check_nominal(float(result.nominal_value))
    if mismatch:
        return mismatch
    changes = f" ({'; '.join(limit.changes)})" if limit.changes else ""
    return TargetYield(target.name, limit.unit, limit.definition + changes, np.asarray(result.samples, dtype=float),
                       float(result.nominal_value), limit.lower, limit.upper,
                       result.yield_analysis(lower=limit.lower, upper=limit.upper), result,
                       location=limit.location)


def _from_formula(design: Any, target: Any, tolerances: Any, samples: int, seed: int) -> TargetYield | str:
    from circuitlab.tolerance.yield_ import yield_analysis

    resolved = tolerances.resolve(design.linear_circuit())
    factors, _redrawn = resolved.sample(seed, 0, samples)
    environment = design.formula_environment()
    nominal = float(target.formula.evaluate(environment))
    environment.update(resolved.values(factors))
    try:
        values = np.broadcast_to(np.asarray(target.formula.evaluate(environment), dtype=float), (samples,))
    except Exception as error:  # noqa: BLE001 - a formula that does not vectorize is reported, not fatal
        return f"its formula cannot be evaluated on the samples ({error})"
    outcome = yield_analysis(values, lower=target.low, upper=target.high, factors=factors, paths=resolved.paths,
                             metric=target.name, unit=target.unit)
    return TargetYield(target.name, target.unit, f"closed form {target.formula.text}", np.array(values),
                       nominal, target.low, target.high, outcome)


def spec_yields(design: Any, *, samples: int, seed: int) -> tuple[TargetYield, ...]:
    """The Monte Carlo yield of every ``[spec]`` target of ``design``.

    Parameters
    ----------
    design
        A loaded :class:`~circuitlab.design.Design`.
    samples
        Monte Carlo samples per target (the same draws for every target).
    seed
        Random seed (recorded by the report).

    Returns
    -------
    tuple of TargetYield
        One per target with limits, in file order.

    Examples
    --------
    >>> from circuitlab.design import load_design
    >>> rows = spec_yields(load_design("designs/accelerometer_rc"), samples=200, seed=1)
    >>> [(row.name, row.unit) for row in rows]
    [('fc_hz', 'Hz')]
    """
    tolerances = _tolerances(design)
    rows = []
    for target in design.spec.targets:
        if target.low is None and target.high is None:
            continue
        reasons = []
        found: TargetYield | str | None = None
        if target.measure is not None:
            found = _from_metric(design, target, tolerances, samples, seed)
            if isinstance(found, str):
                reasons.append(found)
        if not isinstance(found, TargetYield) and target.formula is not None:
            found = _from_formula(design, target, tolerances, samples, seed)
            if isinstance(found, TargetYield) and reasons:
                found = TargetYield(**{**found.__dict__, "note": "sampled through its closed form, as no Monte "
                                                                 f"Carlo metric reproduces its measurement: "
                                                                 f"{reasons[0]}"})
            elif isinstance(found, str):
                reasons.append(found)
        if isinstance(found, TargetYield):
            rows.append(found)
        else:
            rows.append(TargetYield(target.name, target.unit, "not sampled", None, None, target.low, target.high,
                                    note="; ".join(reasons) or "neither a measurement nor a formula"))
    return tuple(rows)
