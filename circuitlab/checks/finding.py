"""The common result type of every design-rule check."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import field
from typing import Any

from circuitlab.data_classes import dataclass

__all__ = ["SEVERITIES", "Finding", "worst_severity"]

#: Severities from best to worst.
SEVERITIES: tuple[str, ...] = ("pass", "info", "warning", "fail")


@dataclass(frozen=True)
class Finding:
    """One result of a design-rule check.

    Attributes
    ----------
    id
        The check id (``gbw``, ``slew``, ``output-swing``, ...).
    severity
        ``"pass"``, ``"info"``, ``"warning"`` or ``"fail"``.
    measured
        The measured quantity (in ``unit``), or ``None``.
    limit
        The limit it is compared with (in ``unit``), or ``None``.
    unit
        Unit of ``measured`` and ``limit`` (``"Hz"``, ``"V/us"``, ``"dB"``...).
    explanation
        One sentence saying what was found and why it matters.
    elements
        Designators involved (``("X1",)``, ``("R6", "C6")``).
    margin
        Relative margin to the limit where it makes sense: > 0 passes,
        0 is at the limit, < 0 fails (used to report "margin lost").
    suggestion
        Optional remedy.
    details
        Further numbers (JSON-ready), e.g. the noise gain of a stage.
    """

    id: str
    severity: str
    measured: float | None
    limit: float | None
    unit: str
    explanation: str
    elements: tuple[str, ...] = ()
    margin: float | None = None
    suggestion: str | None = None
    details: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.severity not in SEVERITIES:
            raise ValueError(f"severity must be one of {SEVERITIES}, got {self.severity!r}")
        object.__setattr__(self, "elements", tuple(self.elements))

    @property
    def key(self) -> tuple[str, tuple[str, ...]]:
        """Identity of the finding across two runs: check id and elements."""
        return self.id, self.elements

    @property
    def failed(self) -> bool:
        """Whether the severity is ``"fail"``."""
        return self.severity == "fail"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (non-finite numbers become ``None``)."""
        return {
            "id": self.id,
            "severity": self.severity,
            "measured": _clean(self.measured),
            "limit": _clean(self.limit),
            "unit": self.unit,
            "explanation": self.explanation,
            "elements": list(self.elements),
            "margin": _clean(self.margin),
            "suggestion": self.suggestion,
            "details": {k: _clean(v) for k, v in self.details.items()},
        }


def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if hasattr(value, "item") and not isinstance(value, (list, tuple, dict)):
        try:
            return _clean(value.item())
        except (ValueError, AttributeError):
            return value
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    return value


def worst_severity(findings) -> str:
    """The worst severity among ``findings``, ordered ``pass < info < warning < fail``.

    Parameters
    ----------
    findings
        Iterable of :class:`Finding`; ``"pass"`` when empty.

    Examples
    --------
    >>> worst_severity([Finding("gbw", "warning", 1.0, 2.0, "Hz", "low"), Finding("nyquist", "pass", 3.0, 2.0, "Hz", "ok")])
    'warning'
    """
    worst = 0
    for finding in findings:
        worst = max(worst, SEVERITIES.index(finding.severity))
    return SEVERITIES[worst]
