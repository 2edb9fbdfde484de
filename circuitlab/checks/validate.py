"""Validating a PCB's bill of materials against its design: :func:`validate_bom`.

The BOM's values (and tolerances and packages) are substituted into the
design, the specification and every check are rerun, and each deviation
from the nominal design is reported with the designators involved:

* ``value-changed`` (info): a value differs from the netlist;
* ``part-mismatch`` (fail): a diode or op-amp part number differs from ``[parts]``;
* ``tolerance-looser`` (warning): a tolerance looser than ``[tolerances]`` assumes;
* ``not-in-series`` (warning): a value outside the declared E-series;
* ``spec-missed`` (fail): a specification target the nominal design meets is missed;
* ``check-failed`` (fail): a check the nominal design passes fails;
* ``check-worse`` (warning): a check result degrades to a warning;
* ``margin-lost`` (warning): still passing, but most of the margin is gone;
* ``failing-worse`` (fail): fails on the nominal design too, and the BOM makes it
  meaningfully worse (its margin drops by more than :data:`WORSE_MARGIN` of the limit);
* ``still-failing`` (info): fails on the nominal design too, no worse on the PCB
  (not caused by the BOM, but the PCB carries the design's failure).

:attr:`ValidationReport.exit_code` (the ``circuitlab validate`` status):

* 0: the PCB matches the design and every check passes on the PCB's values;
* 1: the BOM causes a failure (a deviation at fail level: a wrong part, a missed
  target or a failed check the design passes, a failing check made worse);
* 3: the PCB matches the design, but the design itself fails on the PCB's values
  (only ``still-failing`` failures): fix the design, not the BOM;
* (2 is the command line's status for an unreadable or mismatched BOM.)
"""

from __future__ import annotations

import fnmatch
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from circuitlab.checks.finding import SEVERITIES, Finding
from circuitlab.checks.run import CheckReport, run_checks
from circuitlab.design.model import PACKAGE_RATINGS_W, Design, Tolerance
from circuitlab.io.bom import Bom, BomError, read_bom
from circuitlab.netlist.elements import Diode, OpAmp
from circuitlab.values import format_spice

__all__ = ["Deviation", "ValidationReport", "validate_bom", "bom_substitutions", "MARGIN_LOSS_FRACTION",
           "WORSE_MARGIN", "EXIT_DESIGN_FAILS"]

#: a margin counts as lost when it drops by more than this fraction of itself (and by > 0.1)
MARGIN_LOSS_FRACTION = 0.25
#: a failing check counts as made worse when its margin (relative to the limit) drops by more than this
WORSE_MARGIN = 0.05
#: exit status when the PCB matches the design but the design itself fails
EXIT_DESIGN_FAILS = 3


@dataclass(frozen=True)
class Deviation:
    """One difference between the PCB (BOM) and the nominal design."""

    kind: str
    severity: str
    designators: tuple[str, ...]
    message: str
    nominal: float | str | None = None
    actual: float | str | None = None
    unit: str = ""
    check: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary of the fields (non-finite numbers become ``None``)."""
        def clean(value: Any) -> Any:
            return None if isinstance(value, float) and not math.isfinite(value) else value

        return {"kind": self.kind, "severity": self.severity, "designators": list(self.designators),
                "message": self.message, "nominal": clean(self.nominal), "actual": clean(self.actual),
                "unit": self.unit, "check": self.check}


@dataclass(frozen=True)
class ValidationReport:
    """Result of :func:`validate_bom`."""

    design: str
    bom: str
    deviations: tuple[Deviation, ...]
    nominal: CheckReport
    actual: CheckReport
    values: dict[str, float] = field(default_factory=dict)

    @property
    def failed(self) -> bool:
        """Whether any deviation is a fail (the BOM causes a failure: the PCB does not meet the design)."""
        return any(d.severity == "fail" for d in self.deviations)

    @property
    def design_failures(self) -> tuple[Finding, ...]:
        """The checks and targets that fail on the PCB's values (caused by the BOM or not)."""
        return tuple(f for f in self.actual.findings if f.failed)

    @property
    def passed(self) -> bool:
        """Whether the PCB matches the design and every check passes on its values."""
        return not self.failed and not self.design_failures

    @property
    def exit_code(self) -> int:
        """The ``circuitlab validate`` status: 0 all passes, 1 the BOM causes a failure, 3 the design fails."""
        if self.failed:
            return 1
        return EXIT_DESIGN_FAILS if self.design_failures else 0

    @property
    def verdict(self) -> str:
        """One line: the PCB passes, fails, or matches a design that itself fails (naming the checks)."""
        if self.failed:
            return f"the PCB FAILS against {self.design}"
        if self.design_failures:
            return f"the PCB matches {self.design}; the design itself fails: {_failure_names(self.design_failures)}"
        return f"the PCB passes against {self.design}"

    def by_kind(self, kind: str) -> tuple[Deviation, ...]:
        """The deviations of one kind (``"value-changed"``, ``"part-mismatch"``, ``"check-failed"``...)."""
        return tuple(d for d in self.deviations if d.kind == kind)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary: design, bom, failed, passed, exit_code, verdict, design_failures, deviations,
        values and both check reports."""
        return {"design": self.design, "bom": self.bom, "failed": self.failed, "passed": self.passed,
                "exit_code": self.exit_code, "verdict": self.verdict,
                "design_failures": [_failure_name(f) for f in self.design_failures],
                "deviations": [d.to_dict() for d in self.deviations],
                "values": self.values, "nominal": self.nominal.to_dict(), "actual": self.actual.to_dict()}

    def to_json(self, *, indent: int | None = 2) -> str:
        """:meth:`to_dict` as JSON text (``indent`` as for :func:`json.dumps`)."""
        return json.dumps(self.to_dict(), indent=indent, ensure_ascii=False)

    def table(self) -> str:
        """Plain text: one line per deviation, worst first, then a summary."""
        order = sorted(self.deviations, key=lambda d: -SEVERITIES.index(d.severity))
        lines = []
        for d in order:
            label = d.severity.upper() if d.severity in ("fail", "warning") else d.severity
            lines.append(f"{label:8} {d.kind:16} {','.join(d.designators) or '-':14} {d.message}")
        counts = {s: sum(d.severity == s for d in self.deviations) for s in ("fail", "warning", "info")}
        lines.append(f"{self.bom}: {self.verdict} "
                     f"({counts['fail']} fail, {counts['warning']} warning, {counts['info']} info)")
        return "\n".join(lines)


def _failure_name(finding: Finding) -> str:
    name = finding.details.get("target_name") if finding.id == "spec" else finding.id
    return f"{name} ({','.join(finding.elements)})" if finding.elements else str(name)


def _failure_names(findings: Sequence[Finding]) -> str:
    return ", ".join(dict.fromkeys(_failure_name(f) for f in findings))


def _same_part(expected: str, actual: str) -> bool:
    def norm(text: str) -> str:
        return text.upper().replace(" ", "").replace("-", "")

    return norm(actual).startswith(norm(expected))


def bom_substitutions(design: Design, bom: Bom, *, ignore: Sequence[str] = ()) -> tuple[dict[str, float], list[Deviation]]:
    """Match the BOM to the design: values to substitute and the part-level deviations.

    Parameters
    ----------
    design
        The design the PCB is built from.
    bom
        The bill of materials (:func:`circuitlab.io.bom.read_bom`).
    ignore
        Glob patterns of BOM designators to skip (e.g. ``"C10*"`` for decoupling).

    Returns
    -------
    tuple
        ``(values, deviations)``: the BOM values of the R, C and L parts by
        element name, and the :class:`Deviation` list (changed values, looser
        tolerances, unknown packages, wrong diode or op-amp parts, ...).

    Raises
    ------
    BomError
        Unknown designators (with their line) and missing parts.
    """
    elements = {e.name.upper(): e for e in design.circuit.elements}
    board = {name.upper(): name for name in design.board_parts()}
    off_board = design.off_board
    values: dict[str, float] = {}
    deviations: list[Deviation] = []
    listed: set[str] = set()
    nominal_values = design.element_values
    for row in bom:
        name = row.designator
        if any(fnmatch.fnmatchcase(name, pattern.upper()) for pattern in ignore):
            continue
        if name not in board:
            if name in off_board:
                raise BomError(f"{name} is not a PCB part of the design ([parts] off_board or the FSR); "
                               "remove it from the BOM", source=bom.source, line=row.line, element=name)
            if name in elements:
                raise BomError(f"{name} is a {elements[name].kind} of the netlist, not a part to place",
                               source=bom.source, line=row.line, element=name)
            known = ", ".join(sorted(board))
            raise BomError(f"unknown designator (the design's parts are {known})", source=bom.source,
                           line=row.line, element=name)
        listed.add(name)
        actual_name = board[name]
        element = elements[name]
        if element.letter in "RCL":
            nominal = float(nominal_values[actual_name])
            values[actual_name] = row.value  # type: ignore[assignment]
            if abs(row.value / nominal - 1) > 1e-9:  # type: ignore[operator]
                deviations.append(Deviation(
                    "value-changed", "info", (actual_name,),
                    f"{actual_name} is {row.value_text} on the BOM, {format_spice(nominal)} in the design "
                    f"({100 * (row.value / nominal - 1):+.1f} %).", nominal, row.value))
            expected = design.tolerance_of(actual_name)
            if row.tolerance is not None and expected is not None and row.tolerance > expected.relative * (1 + 1e-9):
                deviations.append(Deviation(
                    "tolerance-looser", "warning", (actual_name,),
                    f"{actual_name} is a {100 * row.tolerance:g} % part but the design assumes "
                    f"{100 * expected.relative:g} %.", expected.relative, row.tolerance))
            if element.letter == "R" and row.package and row.package not in PACKAGE_RATINGS_W:
                deviations.append(Deviation(
                    "package-unknown", "info", (actual_name,),
                    f"package {row.package!r} of {actual_name} has no rating in circuitlab; the power check uses "
                    f"{design.package_of(actual_name)}.", None, row.package))
        elif isinstance(element, Diode) or isinstance(element, OpAmp):
            expected_part = (design.parts.diodes.get(actual_name) if isinstance(element, Diode)
                             else design.parts.opamps.get(actual_name, element.model))
            if expected_part is not None and not _same_part(expected_part, row.value_text):
                deviations.append(Deviation(
                    "part-mismatch", "fail", (actual_name,),
                    f"{actual_name} is a {row.value_text} on the BOM but the design is built for a {expected_part}.",
                    expected_part, row.value_text))
    missing = [board[n] for n in board if n not in listed and elements[n].letter in "RCL"
               and not any(fnmatch.fnmatchcase(n, p.upper()) for p in ignore)]
    if missing:
        raise BomError(f"missing part{'s' if len(missing) > 1 else ''} {', '.join(missing)}: the BOM must list "
                       "every resistor, capacitor and inductor of the design", source=bom.source)
    return values, deviations


def _key(finding: Finding) -> tuple[str, tuple[str, ...], Any]:
    return finding.id, finding.elements, finding.details.get("target_name") or finding.details.get("node")


def _compare(nominal: CheckReport, actual: CheckReport, changed: tuple[str, ...]) -> list[Deviation]:
    reference = {_key(f): f for f in nominal.findings}
    deviations = []
    for finding in actual.findings:
        before = reference.get(_key(finding))
        if before is None and finding.id in ("e-series", "power"):
            before = next((f for f in nominal.findings if f.id == finding.id and f.severity == "pass"), None)
        old = SEVERITIES.index(before.severity) if before is not None else 0
        new = SEVERITIES.index(finding.severity)
        involved = tuple(e for e in finding.elements if e in changed) or finding.elements or changed
        name = finding.details.get("target_name") if finding.id == "spec" else finding.id
        text = finding.explanation if finding.id == "spec" else f"{name}: {finding.explanation}"
        if finding.severity == "fail":
            if before is not None and before.severity == "fail" and _worse(before, finding):
                deviations.append(Deviation(
                    "failing-worse", "fail", involved,
                    f"{name}: fails on the nominal design too, and the BOM makes it worse: "
                    f"{_short(before)} -> {_short(finding)} (limit {_short(finding, finding.limit)}). "
                    f"{finding.explanation}", before.measured, finding.measured, finding.unit, finding.id))
            elif before is not None and before.severity == "fail":
                better = _worse(finding, before)
                change = f" (less so on the PCB: {_short(before)} -> {_short(finding)})" if better else ""
                deviations.append(Deviation("still-failing", "info", involved,
                                            f"{name}: fails on the nominal design too{change}: {finding.explanation}",
                                            before.measured, finding.measured, finding.unit, finding.id))
            else:
                kind = "spec-missed" if finding.id == "spec" else "check-failed"
                deviations.append(Deviation(kind, "fail", involved, text,
                                            before.measured if before else None, finding.measured, finding.unit,
                                            finding.id))
            continue
        if new > old and finding.severity == "warning":
            kind = "not-in-series" if finding.id == "e-series" else "check-worse"
            deviations.append(Deviation(kind, "warning", involved, text,
                                        before.measured if before else None, finding.measured, finding.unit,
                                        finding.id))
            continue
        if before is not None and before.margin is not None and finding.margin is not None:
            loss = before.margin - finding.margin
            if before.margin > 0 and loss > max(MARGIN_LOSS_FRACTION * abs(before.margin), 0.1):
                deviations.append(Deviation(
                    "margin-lost", "warning", involved,
                    f"{name}: margin down from {before.margin:.0%} to {finding.margin:.0%} of the allowed band "
                    f"({_value(before)} -> {_value(finding)}).", before.margin, finding.margin, "", finding.id))
    return deviations


def _worse(before: Finding, after: Finding) -> bool:
    """Whether a failing check's margin drops by more than :data:`WORSE_MARGIN` (of its limit)."""
    if before.margin is None or after.margin is None:
        return False
    return before.margin - after.margin > WORSE_MARGIN


def _short(finding: Finding, value: float | None = ...) -> str:  # type: ignore[assignment]
    number = finding.measured if value is ... else value
    return "-" if number is None else f"{number:.3g} {finding.unit}".rstrip()


def _value(finding: Finding) -> str:
    return "-" if finding.measured is None else f"{finding.measured:.4g} {finding.unit}".rstrip()


def validate_bom(
    design: Design,
    bom: Bom | str | Path,
    *,
    ignore: Sequence[str] = (),
) -> ValidationReport:
    """Validate a PCB bill of materials against ``design``.

    Parameters
    ----------
    design
        The nominal design.
    bom
        A :class:`~circuitlab.io.bom.Bom` or the path of a BOM CSV file.
    ignore
        Designator patterns to skip (e.g. ``["C10*"]`` for decoupling capacitors
        that are not in the netlist).

    Returns
    -------
    ValidationReport
        ``.failed`` / ``.exit_code`` (1 when the BOM introduces a failure).
    """
    if not isinstance(bom, Bom):
        bom = read_bom(bom)
    values, deviations = bom_substitutions(design, bom, ignore=ignore)
    actual = design.with_values(values)
    packages = {row.designator: row.package for row in bom
                if row.package in PACKAGE_RATINGS_W and row.designator[:1] == "R"}
    if packages:
        actual = actual.with_packages(packages)
    tolerances = {row.designator: Tolerance(row.tolerance) for row in bom
                  if row.tolerance is not None and row.designator[:1] in "RCL"}
    if tolerances:
        actual = actual.with_tolerances(tolerances)
    changed = tuple(d.designators[0] for d in deviations if d.kind == "value-changed")
    nominal_report = run_checks(design)
    actual_report = run_checks(actual)
    deviations += _compare(nominal_report, actual_report, changed)
    return ValidationReport(design=design.name, bom=bom.source, deviations=tuple(deviations),
                            nominal=nominal_report, actual=actual_report, values=values)
