"""The ``[spec]`` of a design as data: operating conditions, targets and how each is measured.

Kept apart from :mod:`circuitlab.design.model` (which re-exports them) so that
:mod:`circuitlab.design.spec`, which evaluates the targets, and the design model, which
offers :meth:`~circuitlab.design.Design.evaluate_spec`, import it without importing each other.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import field
from typing import Any

from circuitlab.data_classes import dataclass
from circuitlab.errors import DesignError
from circuitlab.expressions import Expression

__all__ = ["Measure", "Target", "Spec"]


@dataclass(frozen=True)
class Measure:
    """How a specification target is measured on the circuit (``measure = {...}``).

    ``kind`` is one of ``gain``, ``gain_db``, ``slope``, ``pole``, ``zeta``,
    ``corner``, ``attenuation_db``, ``dc``, ``dc_slope``; ``options`` holds
    the kind's keys (``at_hz``, ``from_hz``...).
    """

    kind: str
    node: str
    options: Mapping[str, Any] = field(default_factory=dict)
    ideal_opamps: bool = False


@dataclass(frozen=True)
class Target:
    """One specification target: limits plus a closed form and/or a measurement.

    ``low``/``high`` are the accepted bounds (``None``: unbounded on that side).
    """

    name: str
    target: float | None
    low: float | None
    high: float | None
    tolerance_text: str | None = None
    unit: str = ""
    formula: Expression | None = None
    measure: Measure | None = None
    note: str = ""

    def accepts(self, value: float) -> bool:
        """Whether ``value`` lies within the bounds."""
        if value != value:  # NaN
            return False
        if self.low is not None and value < self.low:
            return False
        return not (self.high is not None and value > self.high)

    def margin(self, value: float) -> float:
        """Fraction of the tolerance band left: 1 dead on target, 0 at a bound, < 0 outside."""
        if value != value:
            return float("-inf")
        if self.low is not None and self.high is not None:
            center = self.target if self.target is not None else 0.5 * (self.low + self.high)
            half = (self.high - center) if value >= center else (center - self.low)
            if half <= 0:
                return 0.0 if value == center else float("-inf")
            return 1.0 - abs(value - center) / half
        bound = self.low if self.low is not None else self.high
        if bound is None:
            return 1.0
        scale = abs(bound) if bound else 1.0
        return (value - bound) / scale if self.low is not None else (bound - value) / scale

    def describe_limits(self, unit: str | None = None) -> str:
        """``1060 Hz ± 2%``, ``≥ 20 dB``, ``[3.6, 3.9] V`` (``unit`` defaults to the target's)."""
        unit = self.unit if unit is None else unit
        u = f" {unit}" if unit else ""
        if self.target is not None and self.tolerance_text:
            percent = self.tolerance_text.endswith("%")
            return f"{self.target:g}{u} ± {self.tolerance_text}" + ("" if percent else u)
        if self.low is not None and self.high is not None:
            return f"[{self.low:g}, {self.high:g}]{u}"
        if self.low is not None:
            return f"≥ {self.low:g}{u}"
        if self.high is not None:
            return f"≤ {self.high:g}{u}"
        return "-"


@dataclass(frozen=True)
class Spec:
    """``[spec]``: operating conditions and targets."""

    band_hz: tuple[float, float] | None = None
    sampling_rate_hz: float | None = None
    rails_v: tuple[float, float] | None = None
    input_amplitude_v: float | None = None
    force_range_n: tuple[float, float] | None = None
    targets: tuple[Target, ...] = ()

    @property
    def nyquist_hz(self) -> float | None:
        """Half the sampling rate, or ``None``."""
        return None if self.sampling_rate_hz is None else self.sampling_rate_hz / 2

    def target(self, name: str) -> Target:
        """The target called ``name`` (a key of ``[spec]``); raises :class:`DesignError` if none."""
        for item in self.targets:
            if item.name == name:
                return item
        raise DesignError(f"no specification target named {name!r}")
