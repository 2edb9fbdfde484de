"""Validating a PCB against its design: :func:`validate_bom` (values, parts, tolerances, connectivity).

One run reports every finding: the BOM is matched to the design through its ``[board]`` table,
its values, tolerances and packages are substituted into the design, the spec and every check
are rerun and, given a KiCad netlist of the board, its connections are compared
(:mod:`circuitlab.checks.connectivity`).  The finding kinds, their severities and the exit codes
of :attr:`ValidationReport.exit_code` are listed in docs/pcb.md, "4. The findings".
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import field
from pathlib import Path
from typing import Any

from circuitlab.checks.board_parts import Deviation, board_elements, board_part_names, resolve_designator
from circuitlab.checks.finding import SEVERITIES, Finding
from circuitlab.data_classes import dataclass
from circuitlab.design.board import OFF_DESIGN_CLASSES
from circuitlab.checks.run import CheckReport, run_checks
from circuitlab.design.model import PACKAGE_RATINGS_W, Design, Tolerance
from circuitlab.errors import ValueParseError
from circuitlab.io.bom import Bom, BomError, BomRow, read_bom
from circuitlab.io.bom.footprints import CHIP_CODES
from circuitlab.io.bom.values import parse_value_field
from circuitlab.io.kicad_netlist import KicadNetlist, read_kicad_netlist
from circuitlab.netlist import registry
from circuitlab.values import format_spice

__all__ = ["Deviation", "ValidationReport", "BomMatch", "validate_bom", "match_bom",
           "MARGIN_LOSS_FRACTION", "WORSE_MARGIN", "EXIT_DESIGN_FAILS", "FAIL_KINDS"]

#: a margin counts as lost when it drops by more than this fraction of itself (and by > 0.1)
MARGIN_LOSS_FRACTION = 0.25
#: a failing check counts as made worse when its margin (relative to the limit) drops by more than this
WORSE_MARGIN = 0.05
#: exit status when the PCB matches the design but the design itself fails
EXIT_DESIGN_FAILS = 3
#: check-level kinds whose designators make a changed value a wrong value (not a substitution)
FAIL_KINDS = ("spec-missed", "check-failed", "failing-worse")
_RELATIVE_SAME = 1e-9


@dataclass(frozen=True)
class ValidationReport:
    """Result of :func:`validate_bom`: every finding, the check reports on both value sets, the net map.

    Attributes
    ----------
    design, bom
        Design name and BOM source.
    deviations
        Every finding (:class:`Deviation`), BOM first, then checks, then connectivity.
    nominal, actual
        The check reports of the nominal design and of the PCB's values.
    values
        The BOM values substituted, by element.
    tolerances
        Element -> ``{"tolerance": fraction, "origin": "bom" | "design" | "default"}``.
    netlist
        Source of the board netlist compared, or ``None``.
    net_map
        Design node -> board net name (connectivity check), or empty.
    """

    design: str
    bom: str
    deviations: tuple[Deviation, ...]
    nominal: CheckReport
    actual: CheckReport
    values: dict[str, float] = field(default_factory=dict)
    tolerances: dict[str, dict[str, Any]] = field(default_factory=dict)
    netlist: str | None = None
    net_map: dict[str, str] = field(default_factory=dict)

    @property
    def failed(self) -> bool:
        """Whether any finding is a fail (the PCB does not match the design, or the board causes a failure)."""
        return any(d.severity == "fail" for d in self.deviations)

    @property
    def design_failures(self) -> tuple[Finding, ...]:
        """The checks and targets that fail on the PCB's values (caused by the board or not)."""
        return tuple(f for f in self.actual.findings if f.failed)

    @property
    def passed(self) -> bool:
        """Whether the PCB passes: no fail-level finding and every check passes on its values."""
        return not self.failed and not self.design_failures

    @property
    def exit_code(self) -> int:
        """The ``circuitlab validate`` status: 0 passes, 1 a fail-level finding, 3 the design itself fails."""
        if self.failed:
            return 1
        return EXIT_DESIGN_FAILS if self.design_failures else 0

    @property
    def verdict(self) -> str:
        """One line: the PCB passes, fails, or matches a design that itself fails (naming the checks)."""
        if self.failed:
            kinds = ", ".join(dict.fromkeys(d.kind for d in self.deviations if d.severity == "fail"))
            return f"the PCB FAILS against {self.design} ({kinds})"
        if self.design_failures:
            return f"the PCB matches {self.design}; the design itself fails: {_failure_names(self.design_failures)}"
        return f"the PCB passes against {self.design}"

    def by_kind(self, kind: str) -> tuple[Deviation, ...]:
        """The findings of one kind (``"wrong-value"``, ``"missing"``, ``"swapped"``...)."""
        return tuple(d for d in self.deviations if d.kind == kind)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary: verdict and exit code, every finding, values, tolerances, net map, check reports."""
        return {"design": self.design, "bom": self.bom, "netlist": self.netlist, "failed": self.failed,
                "passed": self.passed, "exit_code": self.exit_code, "verdict": self.verdict,
                "design_failures": [_failure_name(f) for f in self.design_failures],
                "deviations": [d.to_dict() for d in self.deviations],
                "values": self.values, "tolerances": self.tolerances, "net_map": self.net_map,
                "nominal": self.nominal.to_dict(), "actual": self.actual.to_dict()}

    def to_json(self, *, indent: int | None = 2) -> str:
        """:meth:`to_dict` as JSON text (``indent`` as for :func:`json.dumps`)."""
        return json.dumps(self.to_dict(), indent=indent, ensure_ascii=False)

    def table(self) -> str:
        """Plain text: one line per finding, worst first, then a summary line with the verdict."""
        order = sorted(self.deviations, key=lambda d: -SEVERITIES.index(d.severity))
        lines = []
        for d in order:
            label = d.severity.upper() if d.severity in ("fail", "warning") else d.severity
            lines.append(f"{label:8} {d.kind:18} {','.join(d.designators) or '-':14} {d.message}")
        counts = {s: sum(d.severity == s for d in self.deviations) for s in ("fail", "warning", "info")}
        checked = f"{self.bom} + {self.netlist}" if self.netlist and self.netlist != self.bom else self.bom
        lines.append(f"{checked}: {self.verdict} "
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


@dataclass(frozen=True)
class BomMatch:
    """The BOM matched to the design (:func:`match_bom`).

    Attributes
    ----------
    values
        BOM values of the R, C and L parts that differ from the design, by element.
    changed
        Element -> (design value, BOM value, BOM row) of every differing value
        (a 0 Ω jumper included, though it is not substituted).
    deviations
        Part-level findings.
    tolerances
        Element -> (tolerance, origin).
    packages
        Resistor -> BOM package with a power rating.
    """

    values: dict[str, float]
    changed: dict[str, tuple[float, float, BomRow]]
    deviations: list[Deviation]
    tolerances: dict[str, tuple[float, str]]
    packages: dict[str, str]


def _row_value(design: Design, row: BomRow, element: Any) -> float | None:
    """The row's R/C/L value read as the element's kind (``RV1``-style prefixes are read here)."""
    if row.value is not None or not row.populate:
        return row.value
    key = registry.bom_value_key(element)
    if row.value_error is not None or row.designator[:1] != key:
        try:
            return parse_value_field(element.name, row.value_text, letter=key).value
        except ValueParseError as error:
            raise BomError(error.message, line=row.line, element=row.designator) from None
    return None


def match_bom(design: Design, bom: Bom, *, ignore: Sequence[str] = ()) -> BomMatch:
    """Match every BOM row to the design and list the part-level findings.

    Parameters
    ----------
    design
        The design the PCB is built from (its ``[board]`` maps packages and
        classifies off-design parts).
    bom
        The bill of materials.
    ignore
        Glob patterns of BOM designators to classify as off-design without a
        ``[board]`` entry (``"C10*"``).

    Raises
    ------
    BomError
        An R/C/L value that cannot be read as its design element's kind.
    """
    import fnmatch

    elements = board_elements(design)  # channel parts of a hierarchical board by flattened path (X3.R1)
    nominal_values = design.element_values
    deviations: list[Deviation] = []
    listed: dict[str, BomRow] = {}
    values: dict[str, float] = {}
    changed: dict[str, tuple[float, float, BomRow]] = {}
    tolerances: dict[str, tuple[float, str]] = {}
    packages: dict[str, str] = {}
    for issue in bom.issues:
        deviations.append(Deviation("bom-issue", "warning", issue.designators, f"{bom.source}:{issue.line}: "
                                    f"{issue.message}.", line=issue.line))
    for row in bom:
        where = f"{bom.source}:{row.line}"
        resolved = resolve_designator(design, row.designator)
        if resolved.kind not in ("part", "package", "unit") and any(
                fnmatch.fnmatchcase(row.designator, pattern.upper()) for pattern in ignore):
            resolved = type(resolved)("off-design", detail="ignored (--ignore)")
        if resolved.kind == "off-design":
            if not row.populate:
                deviations.append(Deviation("dnp", "info", (row.designator,), f"{row.designator} "
                                            f"({OFF_DESIGN_CLASSES.get(resolved.detail, resolved.detail)}) is marked not fitted ({where}).", line=row.line))
            else:
                deviations.append(Deviation("off-design", "info", (row.designator,),
                                            f"{row.designator} {row.value_text or ''} is a {OFF_DESIGN_CLASSES.get(resolved.detail, resolved.detail)} "
                                            f"the design does not simulate ({where}).".replace("  ", " "),
                                            line=row.line))
            continue
        if resolved.kind in ("off-board", "netlist-element", "unknown"):
            if resolved.kind == "off-board":
                why = "is off board in the design ([parts] off_board, or the sensor): remove it from the BOM"
            elif resolved.kind == "netlist-element":
                why = f"is a {resolved.detail} of the netlist, not a part to place"
            else:
                why = ("is not in the design: declare it in [board] (decoupling, connectors, test_points, other, "
                       "or a package such as U1 = [\"X1\", \"X2\"]) if it belongs on the board")
            deviations.append(Deviation("extra", "fail", (row.designator,), f"{row.designator} {why} ({where}).",
                                        None, row.value_text, line=row.line))
            continue
        for instance, unit in zip(resolved.instances, resolved.units):
            if instance in listed:
                first = listed[instance]
                deviations.append(Deviation("extra", "fail", (row.designator, instance),
                                            f"{instance} is listed twice: as {first.designator} (line {first.line}) "
                                            f"and as {row.designator} ({where}).", line=row.line))
                continue
            listed[instance] = row
            element = elements[instance]
            label = instance if row.designator == instance.upper() else f"{instance} ({row.designator})"
            if not row.populate:
                deviations.append(Deviation("dnp", "fail", (instance,), f"{label} is marked not fitted on the "
                                            f"BOM ({where}), but the design needs it.", line=row.line))
                continue
            if element.bom_role == "value":
                _match_passive(design, row, element, label, where, nominal_values, values, changed, tolerances,
                               packages, deviations)
            elif element.bom_role == "part":
                expected = (design.parts.diodes.get(instance) if registry.is_diode(element)
                            else design.parts.opamps.get(instance, element.model))
                if expected is not None and not _same_part(expected, row.value_text):
                    deviations.append(Deviation(
                        "part-mismatch", "fail", (instance,),
                        f"{label} is a {row.value_text or '(no value)'} on the BOM ({where}) but the design is "
                        f"built for a {expected}.", expected, row.value_text, line=row.line))
    for name in board_part_names(design):
        if name in listed:
            continue
        holder = design.board.holder_of(name)
        hint = f" (nor {holder[0]}, the package holding it)" if holder else ""
        deviations.append(Deviation("missing", "fail", (name,), f"{name} ({elements[name].kind}) is not on the "
                                    f"BOM{hint}.", nominal_values.get(name, getattr(elements[name], "model", None))))
    for name, element in elements.items():
        if element.bom_role == "value" and name in listed and name not in tolerances and listed[name].populate:
            assumed = design.board.default_tolerance[registry.bom_value_key(element)]
            tolerances[name] = (assumed, "default")
            deviations.append(Deviation("tolerance-default", "info", (name,),
                                        f"neither the BOM nor the design gives {name} a tolerance: "
                                        f"{100 * assumed:g} % assumed ([board] default_tolerance)."))
    return BomMatch(values=values, changed=changed, deviations=deviations, tolerances=tolerances,
                    packages=packages)


def _match_passive(design: Design, row: BomRow, element: Any, label: str, where: str, nominal_values: dict,
                   values: dict, changed: dict, tolerances: dict, packages: dict, deviations: list) -> None:
    name = element.name
    value = _row_value(design, row, element)
    if value is None:
        raise BomError(f"no value for {element.kind} {name}", source=None, line=row.line, element=row.designator)
    nominal = float(nominal_values[name])
    if not math.isclose(value, nominal, rel_tol=_RELATIVE_SAME):
        changed[name] = (nominal, value, row)
        if value > 0:
            values[name] = value
    expected = design.tolerance_of(name)
    if row.tolerance is not None:
        tolerances[name] = (row.tolerance, "bom")
        if expected is not None and row.tolerance > expected.relative * (1 + _RELATIVE_SAME):
            deviations.append(Deviation(
                "tolerance-looser", "warning", (name,),
                f"{label} is a {100 * row.tolerance:g} % part on the BOM ({where}) but the design assumes "
                f"{100 * expected.relative:g} %.", expected.relative, row.tolerance, line=row.line))
    elif expected is not None:
        tolerances[name] = (expected.relative, "design")
    if row.package:
        designed = design.package_of(name)
        if row.package in PACKAGE_RATINGS_W:
            if registry.is_a(element, registry.RESISTOR):
                packages[name] = row.package
            if row.package != designed:
                deviations.append(Deviation(
                    "package", "warning", (name,),
                    f"{label} is a {row.package} on the BOM ({where}), the design assumes {designed}"
                    f"{' (the power check is rerun with it)' if registry.is_a(element, registry.RESISTOR) else ''}.",
                    designed, row.package, line=row.line))
        elif registry.is_a(element, registry.RESISTOR) and row.package not in CHIP_CODES:
            deviations.append(Deviation(
                "package-unknown", "info", (name,),
                f"package {row.package!r} of {label} ({where}) has no power rating in circuitlab; the power "
                f"check uses {designed}.", None, row.package, line=row.line))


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
        # a channel's finding (elements: its instance X3) involves the changed parts inside it (X3.R2)
        involved = (tuple(e for e in finding.elements if e in changed)
                    or tuple(c for c in changed if any(c.upper().startswith(e.upper() + ".") for e in finding.elements))
                    or finding.elements or changed)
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


def _value_findings(design: Design, match: BomMatch, check_deviations: Sequence[Deviation],
                    allow_substitutes: bool, source: str) -> list[Deviation]:
    """Each changed value is a wrong value (a failing target or check involves it) or a substitution."""
    failing = {name for d in check_deviations if d.kind in FAIL_KINDS for name in d.designators}
    findings = []
    for name, (nominal, value, row) in match.changed.items():
        label = name if row.designator == name.upper() else f"{name} ({row.designator})"
        where = f"{source}:{row.line}"
        change = f"{row.value_text.strip()} on the BOM ({where}), {format_spice(nominal)} in the design"
        if value == 0:
            findings.append(Deviation("wrong-value", "fail", (name,), f"{label} is a 0 Ω jumper: {change}; the "
                                      "checks keep the design's value for it.", nominal, value, line=row.line))
            continue
        change += f" ({100 * (value / nominal - 1):+.1f} %)"
        if name in failing:
            findings.append(Deviation("wrong-value", "fail", (name,), f"{label} is {change}, and the PCB misses "
                                      "a target or check with it (below).", nominal, value, line=row.line))
            continue
        declared = any(math.isclose(value, allowed, rel_tol=1e-6) for allowed in design.board.substitutes.get(name, ()))
        if declared or allow_substitutes:
            how = "[board] substitutes" if declared else "--allow-substitutes"
            findings.append(Deviation("substitution", "info", (name,), f"{label} is {change}; allowed by {how}, "
                                      "and the spec and checks hold with it.", nominal, value, line=row.line))
        else:
            findings.append(Deviation(
                "substitution", "fail", (name,),
                f"{label} is {change}; the spec and checks still hold, but the substitution is not declared: "
                f"allow it with --allow-substitutes or [board] substitutes = {{ {name} = [\"{row.value_text.strip()}\"] }}.",
                nominal, value, line=row.line))
    return findings


def _bom_against_netlist(design: Design, bom: Bom, drawn: Bom) -> list[Deviation]:
    """Where the BOM and the board netlist (normally exported from one schematic) disagree.

    Parts are compared as the design sees them: ``X1`` on one side and ``U1`` (holding X1) on the
    other are the same part.
    """
    def covers(designator: str) -> set[str]:
        resolved = resolve_designator(design, designator)
        return set(resolved.instances) if resolved.kind in ("part", "package", "unit") else {designator}

    findings = []
    rows = {row.designator: row for row in bom}
    on_bom = set().union(*(covers(row.designator) for row in bom))
    on_board = set().union(*(covers(part.designator) for part in drawn))
    for part in drawn:
        row = rows.get(part.designator)
        where = f"{drawn.source}:{part.line}"
        if row is None:
            if part.populate and not covers(part.designator) <= on_bom:
                findings.append(Deviation("bom-netlist", "warning", (part.designator,),
                                          f"{part.designator} is on the board ({where}) but not on the BOM {bom.source}.",
                                          line=part.line))
            continue
        same = (row.value is not None and part.value is not None and math.isclose(row.value, part.value, rel_tol=1e-9)) \
            or row.value_text.strip().upper() == part.value_text.strip().upper()
        if not same:
            findings.append(Deviation("bom-netlist", "warning", (part.designator,),
                                      f"{part.designator} is {row.value_text.strip()} on the BOM ({bom.source}:{row.line}) but "
                                      f"{part.value_text.strip()} in the board netlist ({where}).",
                                      part.value_text, row.value_text, line=row.line))
    drawn_names = {part.designator for part in drawn}
    for row in bom:
        if row.designator not in drawn_names and row.populate and not covers(row.designator) <= on_board:
            findings.append(Deviation("bom-netlist", "warning", (row.designator,),
                                      f"{row.designator} is on the BOM ({bom.source}:{row.line}) but not in the board "
                                      f"netlist {drawn.source}.", line=row.line))
    return findings


def validate_bom(
    design: Design,
    bom: Bom | str | Path | None = None,
    *,
    netlist: KicadNetlist | str | Path | None = None,
    ignore: Sequence[str] = (),
    allow_substitutes: bool = False,
    columns: dict[str, str] | None = None,
) -> ValidationReport:
    """Validate a PCB (its BOM and, optionally, its KiCad netlist) against ``design``.

    Parameters
    ----------
    design
        The nominal design.
    bom
        A :class:`~circuitlab.io.bom.Bom` or a BOM file (CSV or KiCad netlist);
        ``None`` takes the components of ``netlist``.
    netlist
        The board's KiCad netlist (file or :class:`~circuitlab.io.kicad_netlist.KicadNetlist`)
        whose connections are compared with the design's, or ``None``.  When
        neither is given, the design's ``[board] bom`` and ``netlist`` are used.
    ignore
        Designator globs to classify as off-design without a ``[board]`` entry.
    allow_substitutes
        Accept every in-spec value that differs from the design (info, not fail).
    columns
        Role -> header name for a CSV layout the automatic mapping does not know.

    Returns
    -------
    ValidationReport
        Every finding, ``.exit_code`` (0 passes, 1 fails, 3 the design itself fails).

    Raises
    ------
    BomError
        An unreadable BOM or netlist, or neither given nor declared.
    """
    from circuitlab.checks.connectivity import check_connectivity
    from circuitlab.io.kicad_netlist import bom_from_netlist

    if bom is None and netlist is None:
        bom, netlist = design.board.bom, design.board.netlist
        if bom is None and netlist is None:
            raise BomError("no BOM or board netlist given, and [board] of the design names none",
                           source=str(design.source))
    board_netlist = read_kicad_netlist(netlist) if isinstance(netlist, (str, Path)) else netlist
    if bom is None:
        bom = bom_from_netlist(board_netlist)  # type: ignore[arg-type]
    elif not isinstance(bom, Bom):
        bom = read_bom(bom, columns=columns)
    try:
        match = match_bom(design, bom, ignore=ignore)
    except BomError as error:
        raise error.located(source=bom.source) from None
    actual = design.with_values(match.values)
    if match.packages:
        actual = actual.with_packages(match.packages)
    bom_tolerances = {name: Tolerance(value) for name, (value, origin) in match.tolerances.items() if origin == "bom"}
    if bom_tolerances:
        actual = actual.with_tolerances(bom_tolerances)
    nominal_report = run_checks(design)
    same = not match.values and not match.packages
    actual_report = nominal_report if same else run_checks(actual)
    check_deviations = _compare(nominal_report, actual_report, tuple(match.changed))
    deviations = _value_findings(design, match, check_deviations, allow_substitutes, bom.source)
    deviations += match.deviations + check_deviations
    net_map: dict[str, str] = {}
    if board_netlist is not None and bom.source != board_netlist.source:
        deviations += _bom_against_netlist(design, bom, bom_from_netlist(board_netlist))
    if board_netlist is not None:
        connectivity = check_connectivity(design, board_netlist)
        deviations += connectivity.deviations
        net_map = connectivity.net_map
    tolerances = {name: {"tolerance": value, "origin": origin} for name, (value, origin) in match.tolerances.items()}
    return ValidationReport(design=design.name, bom=bom.source, deviations=tuple(deviations),
                            nominal=nominal_report, actual=actual_report, values=match.values,
                            tolerances=tolerances, netlist=board_netlist.source if board_netlist else None,
                            net_map=net_map)
