"""Which ``[spec]`` target of a design a Monte Carlo metric is judged against, and how.

A yield is only meaningful against a limit that measures the *same* thing:
:func:`spec_for_metric` finds the design's specification target whose
measurement (``measure = {kind = ...}`` in design.toml) is the metric, and
returns the metric rebuilt with the target's definition:

================  ==============================================  =============================
metric            spec measure                                    definition taken from the spec
================  ==============================================  =============================
``gain_db`` @ F   ``gain_db`` or ``gain`` (V/V, limits converted  ``ideal_opamps``
                  to 20 log10) at ``at_hz = F``
``f3db``          ``corner``; ``edge = "low"`` is the first       edge (when ``--edge`` is not
                  crossing, ``"high"`` the last                   given), ``reference = "peak"``
                                                                  or ``"ideal_peak"`` (3.01 dB
                                                                  below the sample's ideal-op-amp
                                                                  peak), the 1 Hz-10 MHz band,
                                                                  ``ideal_opamps``
``f0``            ``pole`` (complex pair, or a section            ``ideal_opamps``; the pair
                  ``after = NODE``)                               nearest the spec's nominal pole
``zeta``          ``zeta``                                        as for ``f0``
``dc_v``          ``dc`` with ``values`` equal to ``--at``        ``ideal_opamps``
================  ==============================================  =============================

The node must be the metric's.  A target that would need a different
definition than the one asked for explicitly (``--reference-db``,
``--drop-db``, ``--ideal-opamps`` against a measurement with the op-amp
models) is not used, and the reason is returned.  After the run,
:meth:`SpecLimit.check_nominal` compares the metric of the nominal circuit
with the spec's own measurement of the nominal design (relative 1e-6): a
mismatch means the definitions still differ, and the spec is not applied.

Example
-------
>>> from circuitlab.design import load_design
>>> from circuitlab.tolerance.metrics import F3db
>>> match = spec_for_metric(load_design("designs/slip_stage"), F3db("out"))
>>> match.limit.name, match.limit.metric.level_reference, match.limit.location.endswith("design.toml:26")
('f3db_low_hz', 'ideal_peak', True)
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import field, replace
from typing import Any

from circuitlab.data_classes import dataclass
from circuitlab.tolerance.metrics import (
    DB_HALF_POWER,
    F0,
    AttenuationDb,
    DcOutput,
    DcSlope,
    F3db,
    GainDb,
    Metric,
    SlopeDb,
    Zeta,
)

__all__ = ["SpecLimit", "SpecMatch", "MetricLimits", "spec_for_metric", "resolve_limits", "target_metric",
           "NOMINAL_RTOL", "CORNER_BAND"]

#: the metric of the nominal circuit must equal the spec's own nominal measurement to this (relative)
NOMINAL_RTOL = 1e-6
#: search band of a design's ``corner`` measurement (Hz), see :func:`circuitlab.design.spec.measure`
CORNER_BAND = (1.0, 1e7)


@dataclass(frozen=True)
class SpecLimit:
    """A specification target used as the limits of a Monte Carlo metric.

    Attributes
    ----------
    name
        The target's key in ``[spec]`` (``f3db_low_hz``).
    lower, upper
        Limits in the metric's unit (``None``: unbounded), e.g. a V/V gain
        spec converted to dB.
    limits_text
        The target's limits as design.toml states them (``850 Hz ± 2%``).
    location
        ``design.toml:LINE`` of the target.
    metric
        The metric rebuilt with the target's definition.
    ideal_opamps
        Whether the target is measured with ideal op-amps (the Monte Carlo
        must then run with them).
    definition
        One line: how the metric is measured for this target.
    changes
        What differs from the metric that was asked for (empty when nothing).
    spec_nominal
        The spec's own measurement of the nominal design, in the metric's unit.
    """

    name: str
    lower: float | None
    upper: float | None
    limits_text: str
    location: str
    metric: Metric
    ideal_opamps: bool
    definition: str
    changes: tuple[str, ...] = ()
    spec_nominal: float | None = None
    unit: str = ""

    def check_nominal(self, nominal_value: float) -> str | None:
        """``None`` when ``nominal_value`` (a run's nominal metric) equals :attr:`spec_nominal`,
        else why the spec cannot be applied (the definitions differ)."""
        if self.spec_nominal is None or not math.isfinite(self.spec_nominal):
            return None
        scale = max(abs(self.spec_nominal), abs(nominal_value), 1e-300)
        if abs(nominal_value - self.spec_nominal) <= NOMINAL_RTOL * scale:
            return None
        return (f"[spec.{self.name}] not applied: its nominal measurement {self.spec_nominal:.7g}{self._unit} differs "
                f"from this metric's nominal {nominal_value:.7g}{self._unit} (the definitions differ)")

    @property
    def _unit(self) -> str:
        return f" {self.unit}" if self.unit else ""

    def describe(self) -> str:
        """``spec f3db_low_hz (design.toml:26): 850 Hz ± 2% -> [833, 867] Hz``."""
        low = "-inf" if self.lower is None else f"{self.lower:.6g}"
        high = "+inf" if self.upper is None else f"{self.upper:.6g}"
        return f"spec {self.name} ({self.location}): {self.limits_text} -> [{low}, {high}]{self._unit}"

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary: name, location, limits, definition, changes and the spec's nominal."""
        from circuitlab.analysis.results_export import json_safe

        return json_safe({"name": self.name, "location": self.location, "limits": self.limits_text,
                          "lower": self.lower, "upper": self.upper, "unit": self.unit, "definition": self.definition,
                          "ideal_opamps": self.ideal_opamps, "changes": list(self.changes),
                          "spec_nominal": self.spec_nominal})


@dataclass(frozen=True)
class SpecMatch:
    """Result of :func:`spec_for_metric`: the limit used (or ``None``) and why others were not."""

    limit: SpecLimit | None
    skipped: tuple[str, ...] = field(default_factory=tuple)


@dataclass(frozen=True)
class MetricLimits:
    """What a tolerance run judges its metric against, as :func:`resolve_limits` chose it.

    Attributes
    ----------
    metric, ideal_opamps
        The metric and op-amp level to run (a spec's own definition when a spec is used).
    limits
        ``(lower, upper)``, or ``None``: no yield.
    spec
        The ``[spec]`` target the limits come from (``None``: given limits, or none).
    notes
        Why targets were not used (one line each).
    """

    metric: Metric
    ideal_opamps: bool
    limits: tuple[float | None, float | None] | None = None
    spec: SpecLimit | None = None
    notes: tuple[str, ...] = ()

    def checked(self, nominal_value: float) -> MetricLimits:
        """These limits, or none when the run's nominal differs from the spec's (:meth:`SpecLimit.check_nominal`)."""
        mismatch = self.spec.check_nominal(float(nominal_value)) if self.spec is not None else None
        if mismatch is None:
            return self
        return replace(self, limits=None, spec=None, notes=(*self.notes, mismatch))


def resolve_limits(
    design: Any,
    metric: Metric,
    *,
    lower: float | None = None,
    upper: float | None = None,
    use_spec: bool = True,
    ideal_opamps: bool = False,
    at: Mapping[str, Any] | None = None,
    edge_given: bool = True,
    band_given: bool = False,
) -> MetricLimits:
    """The limits of ``metric``: ``lower``/``upper`` when given, else the design's matching ``[spec]`` target.

    A matching target (:func:`spec_for_metric`) brings its own metric and op-amp level;
    :meth:`MetricLimits.checked` drops it after the run when the nominals differ.

    Parameters
    ----------
    design
        A loaded design, or None (a plain netlist: no spec).
    metric
        The metric asked for.
    lower, upper, use_spec
        Explicit limits (either one overrides the spec); False: no ``[spec]`` lookup (``--no-spec``).
    ideal_opamps, at, edge_given, band_given
        As for :func:`spec_for_metric`; ``at`` values may be SPICE text (``"0.2"``, ``"1k"``).
    """
    from circuitlab.values import parse_value

    if lower is not None or upper is not None:
        return MetricLimits(metric, ideal_opamps, (lower, upper))
    if design is None or not use_spec:
        return MetricLimits(metric, ideal_opamps)
    values = {name: parse_value(str(value)) for name, value in (at or {}).items()}
    match = spec_for_metric(design, metric, ideal_opamps=ideal_opamps, at=values, edge_given=edge_given,
                            band_given=band_given)
    notes = match.skipped
    if match.limit is None:
        if not notes:
            notes = (f"no [spec] target of {design.name} measures the {metric.label()}: no yield (give "
                     "--lower/--upper)",)
        return MetricLimits(metric, ideal_opamps, notes=notes)
    spec = match.limit
    return MetricLimits(spec.metric, spec.ideal_opamps, (spec.lower, spec.upper), spec, notes)


def _target_line(design: Any, name: str) -> str:
    source = getattr(design, "source", None)
    if source is None:
        return "design.toml"
    try:
        lines = source.read_text(encoding="utf-8").splitlines()
    except OSError:
        return str(source)
    in_spec = False
    key = re.compile(r'^\s*"?' + re.escape(name) + r'"?\s*=')
    for number, line in enumerate(lines, 1):
        if re.match(r"^\s*\[", line):
            in_spec = bool(re.match(r"^\s*\[\s*spec\s*\]", line))
            if re.match(r"^\s*\[\s*spec\s*\.\s*" + re.escape(name) + r"\s*\]", line):
                return f"{source}:{number}"
            continue
        if in_spec and key.match(line):
            return f"{source}:{number}"
    return str(source)


def _close(a: float, b: float, rtol: float = 1e-9) -> bool:
    return abs(a - b) <= rtol * max(abs(a), abs(b))


def _db(value: float | None) -> float | None:
    if value is None:
        return None
    return 20 * math.log10(value) if value > 0 else None


def spec_for_metric(
    design: Any,
    metric: Metric,
    *,
    ideal_opamps: bool = False,
    at: Mapping[str, Any] | None = None,
    edge_given: bool = True,
    only: str | None = None,
    band_given: bool = False,
) -> SpecMatch:
    """The ``[spec]`` target of ``design`` that ``metric`` can be judged against.

    Parameters
    ----------
    design
        A :class:`circuitlab.design.Design`.
    metric
        The metric asked for (:mod:`circuitlab.tolerance.metrics`).
    ideal_opamps
        Whether the user asked for ideal op-amps (``--ideal-opamps``).
    at
        Element or ``.param`` settings applied first (``--at F=0.2``): the
        spec's nominal is measured on the design with them, and a ``dc``
        target applies when its ``values`` are these.
    edge_given
        Whether an ``f3db`` metric's ``edge`` was chosen explicitly; when not,
        the target's edge is taken.
    only
        Consider only the target of this name.
    band_given
        Whether an ``f3db`` metric's search band (``fstart``/``fstop``) was
        chosen explicitly (``--fstart``/``--fstop``): it is then kept instead
        of the spec measurement's 1 Hz-10 MHz band.

    Returns
    -------
    SpecMatch
        The first applicable target (file order) as a :class:`SpecLimit`, and
        the reasons targets of the same quantity were not used.
    """
    from circuitlab.design.model import Measure
    from circuitlab.design.spec import measure

    settings = {str(k).lower(): float(v) for k, v in (at or {}).items()}
    measured_design = design.with_values(dict(at)) if at else design  # the spec's nominal sees --at too
    skipped: list[str] = []
    for target in design.spec.targets:
        spec = target.measure
        if spec is None or spec.node.lower() != metric.node.lower():
            continue
        if only is not None and target.name != only:
            continue
        kind, options = spec.kind, spec.options
        changes: list[str] = []
        lower, upper = target.low, target.high
        unit = metric.unit
        if isinstance(metric, GainDb) and kind in ("gain", "gain_db"):
            if not _close(float(options["at_hz"]), metric.frequency):
                continue
            rebuilt: Metric = metric
            definition = f"gain in dB of V({metric.node}) at {metric.frequency:g} Hz"
            if kind == "gain":
                lower, upper = _db(lower), _db(upper)
                definition += f" (the spec's {target.unit or 'V/V'} limits as 20 log10)"
        elif isinstance(metric, (GainDb, AttenuationDb)) and kind == "attenuation_db":
            if not _close(float(options["at_hz"]), metric.frequency):
                continue
            band = design.spec.band_hz if design.spec.band_hz is not None else (1.0, float(options["at_hz"]))
            rebuilt = AttenuationDb(metric.node, reference=metric.reference, source=metric.source,
                                    frequency=metric.frequency, band=tuple(band))
            definition = rebuilt.label() + f" (peak over {rebuilt.band[0]:g}-{rebuilt.band[1]:g} Hz)"
            if isinstance(metric, GainDb):
                changes.append("attenuation = pass-band peak minus the gain at "
                               f"{metric.frequency:g} Hz, as the spec measures it (not the gain itself)")
        elif isinstance(metric, SlopeDb) and kind == "slope":
            if not (_close(float(options["from_hz"]), metric.from_hz) and _close(float(options["to_hz"]),
                                                                                  metric.to_hz)):
                continue
            rebuilt = metric
            definition = metric.label() + " (dB/decade)"
        elif isinstance(metric, DcSlope) and kind == "dc_slope":
            base = tuple(sorted((str(k), float(v)) for k, v in dict(options.get("values", {})).items()))
            if (metric.parameter.lower() != str(options["param"]).lower()
                    or not _close(metric.low, float(options["from"])) or not _close(metric.high, float(options["to"]))
                    or tuple(sorted(metric.values)) != base):
                continue
            rebuilt = metric
            definition = metric.label()
        elif isinstance(metric, F3db) and kind == "corner":
            edge = "first" if options.get("edge", "low") == "low" else "last"
            if edge_given and edge != metric.edge:
                continue
            if metric.reference_db is not None or not _close(metric.drop_db, DB_HALF_POWER, 1e-6):
                skipped.append(f"[spec.{target.name}] not used: it is the corner {DB_HALF_POWER:.4g} dB below a "
                               "peak, not the crossing asked for (--reference-db/--drop-db)")
                continue
            level = "ideal_peak" if options.get("reference", "peak") == "ideal_peak" else "peak"
            band = (metric.fstart, metric.fstop) if band_given else CORNER_BAND
            rebuilt = replace(metric, edge=edge, level_reference=level, fstart=band[0],
                              fstop=band[1], drop_db=DB_HALF_POWER, ideal_evaluator=None,
                              passband_hz=design.spec.band_hz if level == "peak" else None)
            if level != metric.level_reference:
                changes.append("level 3.01 dB below each sample's peak gain with ideal op-amps (reference = "
                               "\"ideal_peak\"), not below its own peak" if level == "ideal_peak" else
                               "level 3.01 dB below each sample's own peak")
            if edge != metric.edge:
                changes.append(f"the {'lowest' if edge == 'first' else 'highest'} crossing (edge = "
                               f"\"{options.get('edge', 'low')}\")")
            if not band_given and (metric.fstart, metric.fstop) != CORNER_BAND:
                changes.append(f"searched over {CORNER_BAND[0]:g} Hz-{CORNER_BAND[1]:g} Hz like the spec's "
                               "measurement")
            definition = rebuilt.definition()
        elif isinstance(metric, (F0, Zeta)) and kind == ("pole" if isinstance(metric, F0) else "zeta"):
            if kind == "pole" and options.get("pole") == "real":
                continue
            rebuilt = metric
            definition = (f"{'natural frequency' if isinstance(metric, F0) else 'damping'} of the pole pair "
                          f"of V({metric.node})")
        elif isinstance(metric, DcOutput) and kind == "dc":
            values = {str(k).lower(): float(v) for k, v in dict(options.get("values", {})).items()}
            own = {str(k).lower(): float(v) for k, v in metric.values}
            if values != ({**settings, **own} if own else settings):
                continue
            rebuilt = metric
            definition = f"DC V({metric.node})" + (f" at {', '.join(f'{k}={v:g}' for k, v in values.items())}"
                                                    if values else "")
        else:
            continue
        if spec.ideal_opamps and not ideal_opamps:
            changes.append("ideal op-amps (the spec measures with ideal_opamps = true)")
        elif ideal_opamps and not spec.ideal_opamps:
            skipped.append(f"[spec.{target.name}] not used: it is measured with the op-amp models, "
                           "not --ideal-opamps")
            continue
        try:
            spec_nominal = float(measure(measured_design, spec, target=target))
        except Exception as error:  # a measurement that fails cannot be compared
            skipped.append(f"[spec.{target.name}] not used: its measurement fails ({error})")
            continue
        if kind == "gain":
            spec_nominal = _db(spec_nominal) if spec_nominal > 0 else float("nan")
        if isinstance(rebuilt, (F0, Zeta)):
            near = spec_nominal if isinstance(rebuilt, F0) else None
            if near is None:
                pole_options = {k: v for k, v in options.items() if k in ("after", "near_hz")}
                near = float(measure(measured_design, Measure("pole", spec.node, pole_options, spec.ideal_opamps)))
            rebuilt = replace(rebuilt, near=near, nominal_omega=None)
            changes.append(f"the pole pair nearest {near:.5g} Hz (the spec's)")
        if lower is None and upper is None:
            continue
        return SpecMatch(SpecLimit(
            name=target.name, lower=lower, upper=upper, limits_text=target.describe_limits(),
            location=_target_line(design, target.name), metric=rebuilt,
            ideal_opamps=ideal_opamps or spec.ideal_opamps, definition=definition, changes=tuple(changes),
            spec_nominal=spec_nominal, unit=unit), tuple(skipped))
    return SpecMatch(None, tuple(skipped))


def target_metric(design: Any, target: Any) -> Metric | None:
    """The metric that measures ``target`` of ``design`` as its ``measure`` table defines it.

    Every measure kind has one (``gain``/``gain_db`` -> :class:`GainDb`,
    ``attenuation_db`` -> :class:`AttenuationDb`, ``slope`` -> :class:`SlopeDb`,
    ``corner`` -> :class:`F3db`, ``pole``/``zeta`` -> :class:`F0`/:class:`Zeta`,
    ``dc`` -> :class:`DcOutput` with the target's ``values``, ``dc_slope`` ->
    :class:`DcSlope`); pass it to :func:`spec_for_metric` with ``only=target.name``
    for the limits and the definition.  ``None`` for a target without a measure.

    Parameters
    ----------
    design
        A :class:`circuitlab.design.Design`.
    target
        One of ``design.spec.targets``.
    """
    spec = target.measure
    if spec is None:
        return None
    kind, node, options = spec.kind, spec.node, spec.options
    source = design.io.input
    if kind in ("gain", "gain_db"):
        return GainDb(node, source=source, frequency=float(options["at_hz"]))
    if kind == "attenuation_db":
        return AttenuationDb(node, source=source, frequency=float(options["at_hz"]))
    if kind == "slope":
        return SlopeDb(node, source=source, from_hz=float(options["from_hz"]), to_hz=float(options["to_hz"]))
    if kind == "corner":
        return F3db(node, source=source, edge="first" if options.get("edge", "low") == "low" else "last")
    if kind == "pole":
        return F0(node, source=source)
    if kind == "zeta":
        return Zeta(node, source=source)
    if kind == "dc":
        return DcOutput(node, values=tuple((str(k), float(v)) for k, v in dict(options.get("values", {})).items()))
    if kind == "dc_slope":
        return DcSlope(node, parameter=str(options["param"]), low=float(options["from"]), high=float(options["to"]),
                       values=tuple((str(k), float(v)) for k, v in dict(options.get("values", {})).items()))
    return None
