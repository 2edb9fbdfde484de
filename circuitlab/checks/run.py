"""Running the design-rule checks of a design: :func:`run_checks` -> :class:`CheckReport`."""

from __future__ import annotations

import importlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import field, replace
from typing import Any

from circuitlab.checks.finding import SEVERITIES, Finding, worst_severity
from circuitlab.data_classes import dataclass
from circuitlab.design.model import CHECK_IDS, Design
from circuitlab.errors import CircuitlabError, DesignError

__all__ = ["CHECKS", "CheckReport", "run_checks", "spec_findings"]

#: check id -> module under circuitlab.checks (each has ``ID``, ``applies`` and ``check``)
CHECKS: dict[str, str] = {
    "gbw": "gbw",
    "slew": "slew",
    "output-swing": "output_swing",
    "common-mode": "common_mode",
    "diode-drop": "diode_drop",
    "anti-alias": "anti_alias",
    "nyquist": "nyquist",
    "e-series": "e_series",
    "fsr-current": "fsr_current",
    "power": "power",
    "adc-noise": "adc_noise",
    "stability": "stability",
}
assert tuple(CHECKS) == CHECK_IDS


@dataclass(frozen=True)
class CheckReport:
    """Findings of one run of the checks.

    Attributes
    ----------
    design
        Name of the design.
    findings
        All findings, in check order.
    skipped
        ``(check id, reason)`` of checks that did not apply or were disabled.
    values
        Substitutions the run was made with (e.g. a BOM's values).
    notes
        Remarks on how the run was made.
    """

    design: str
    findings: tuple[Finding, ...]
    skipped: tuple[tuple[str, str], ...] = ()
    values: Mapping[str, Any] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    @property
    def worst(self) -> str:
        """Worst severity of the findings."""
        return worst_severity(self.findings)

    @property
    def failed(self) -> bool:
        """Whether any check failed."""
        return any(f.failed for f in self.findings)

    @property
    def exit_code(self) -> int:
        """0 when nothing fails, 1 otherwise (the ``circuitlab check`` status)."""
        return 1 if self.failed else 0

    def by_id(self, check_id: str) -> tuple[Finding, ...]:
        """The findings of one check."""
        return tuple(f for f in self.findings if f.id == check_id)

    def counts(self) -> dict[str, int]:
        """Number of findings of each severity (every severity present, possibly 0)."""
        return {s: sum(f.severity == s for f in self.findings) for s in SEVERITIES}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary: design, worst, failed, counts, values, findings, skipped, notes."""
        return {
            "design": self.design,
            "worst": self.worst,
            "failed": self.failed,
            "counts": self.counts(),
            "values": {k: (v if isinstance(v, (int, float, str)) else str(v)) for k, v in self.values.items()},
            "findings": [f.to_dict() for f in self.findings],
            "skipped": [{"id": i, "reason": r} for i, r in self.skipped],
            "notes": list(self.notes),
        }

    def to_json(self, *, indent: int | None = 2) -> str:
        """:meth:`to_dict` as JSON text (``indent`` as for :func:`json.dumps`)."""
        return json.dumps(self.to_dict(), indent=indent, ensure_ascii=False)

    def table(self) -> str:
        """A plain-text table: id, severity, measured, limit, elements, explanation."""
        rows = [("check", "result", "measured", "limit", "elements")]
        for f in self.findings:
            rows.append((f.id, f.severity.upper() if f.severity in ("fail", "warning") else f.severity,
                         _number(f.measured, f.unit), _number(f.limit, f.unit), ",".join(f.elements[:6])
                         + ("..." if len(f.elements) > 6 else "")))
        widths = [max(len(r[i]) for r in rows) for i in range(5)]
        lines = []
        for index, row in enumerate(rows):
            lines.append("  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip())
            if index:
                finding = self.findings[index - 1]
                lines.append("    " + finding.explanation)
                if finding.suggestion and finding.severity in ("warning", "fail"):
                    lines.append("    suggestion: " + finding.suggestion)
        for check_id, reason in self.skipped:
            lines.append(f"{check_id}: skipped ({reason})")
        for note in self.notes:
            lines.append(f"note: {note}")
        counts = self.counts()
        lines.append(f"{self.design}: " + ", ".join(f"{counts[s]} {s}" for s in SEVERITIES))
        return "\n".join(lines)


def _number(value: float | None, unit: str) -> str:
    if value is None:
        return "-"
    return f"{value:.4g} {unit}".rstrip()


def run_checks(
    design: Design,
    values: Mapping[str, Any] | None = None,
    *,
    only: Sequence[str] | None = None,
) -> CheckReport:
    """Run the design-rule checks of ``design``.

    Parameters
    ----------
    design
        A loaded design (:func:`circuitlab.design.load_design`).
    values
        Element or ``.param`` substitutions to check instead of the nominal
        values (e.g. ``{"R4": "1.2k"}``).
    only
        Run only these check ids (default: the design's ``[checks]``
        selection, i.e. every applicable check).

    Returns
    -------
    CheckReport
        ``.failed`` / ``.exit_code`` tell whether a check failed.
    """
    from circuitlab.checks.context import CheckContext

    if values:
        design = design.with_values(values)
    if only is not None:
        unknown = [c for c in only if c not in CHECKS and c != "spec"]
        if unknown:
            raise DesignError(f"unknown check {unknown[0]!r} (known: {', '.join(CHECKS)}, spec)")
    context = CheckContext(design)
    findings: list[Finding] = []
    skipped: list[tuple[str, str]] = []
    for check_id, module_name in CHECKS.items():
        if only is not None and check_id not in only:
            continue
        if only is None and not design.checks.enabled(check_id):
            skipped.append((check_id, "disabled in [checks]"))
            continue
        module = importlib.import_module(f"circuitlab.checks.{module_name}")
        reason = module.applies(context)
        if reason is not None:
            skipped.append((check_id, reason))
            continue
        try:
            findings.extend(module.check(context))
        except CircuitlabError as error:
            findings.append(Finding(check_id, "fail", None, None, "",
                                    f"The check could not be evaluated: {error}."))
    if (only is None and design.checks.enabled("spec")) or (only is not None and "spec" in only):
        findings.extend(spec_findings(design))
    elif only is None:
        skipped.append(("spec", "disabled in [checks]"))
    return CheckReport(design=design.name, findings=tuple(findings), skipped=tuple(skipped),
                       values=dict(design.values), notes=tuple(dict.fromkeys(context.notes)))


def spec_findings(design: Design) -> list[Finding]:
    """One ``spec`` finding per ``[spec]`` target (pass when the computed value is within bounds).

    Parameters
    ----------
    design
        The design whose targets :func:`circuitlab.design.spec.evaluate_spec` evaluates.

    Returns
    -------
    list of Finding
        A single fail finding when the specification cannot be evaluated.
    """
    from circuitlab.design.channels import channel_design, channels

    design_channels = [c for c in channels(design) if c.output is not None]
    if design_channels:
        # a hierarchical design: every target of every channel, measured on that channel alone
        findings = []
        for channel in design_channels:
            for finding in _spec_findings(channel_design(design, channel)):
                findings.append(replace(finding, elements=finding.elements or (channel.instance,),
                                        details={**finding.details, "channel": channel.instance}))
        return findings
    return _spec_findings(design)


def _spec_findings(design: Design) -> list[Finding]:
    from circuitlab.design.spec import evaluate_spec

    try:
        report = evaluate_spec(design)
    except CircuitlabError as error:
        return [Finding("spec", "fail", None, None, "", f"The specification could not be evaluated: {error}.")]
    elements_by_name = {e.name.lower(): e.name for e in design.circuit.elements}
    findings = []
    for result in report.results:
        target = result.target
        value = result.value
        if value != value and result.formula_value is not None:
            value = result.formula_value
        center = target.target if target.target is not None else value
        limit = target.low if (value < center and target.low is not None) or target.high is None else target.high
        computed = []
        if result.formula_value is not None:
            computed.append(f"closed form {target.formula.text} = {result.formula_value:.5g}")
        if result.error is not None:
            computed.append(f"{target.measure.kind} of V({target.measure.node}) could not be measured: {result.error}")
        elif result.measured_value is not None:
            how = f" ({result.definition})" if result.definition else ""
            computed.append(f"{target.measure.kind} of V({target.measure.node}) = {result.measured_value:.5g}{how}")
        verdict = "within" if result.passed else "outside"
        explanation = (f"{target.name} {verdict} {target.describe_limits()}: " + "; ".join(computed)
                       + (f" ({target.note})" if target.note and not result.passed else "") + ".")
        names = sorted(elements_by_name[n.lower()] for n in (target.formula.names() if target.formula else ())
                       if n.lower() in elements_by_name)
        margin = result.margin
        findings.append(Finding(
            "spec", "pass" if result.passed else "fail", value, limit, target.unit, explanation, tuple(names),
            margin=margin if margin == margin and abs(margin) != float("inf") else None,
            details={"target_name": target.name, "target": target.target, "low": target.low, "high": target.high,
                     "formula_value": result.formula_value, "measured_value": result.measured_value,
                     "definition": result.definition},
        ))
    return findings
