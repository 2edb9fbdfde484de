"""The design data model: a netlist plus what the netlist cannot say.

A :class:`Design` is immutable plain data read from ``designs/<name>/design.toml``
(see :mod:`circuitlab.design.schema` for the file format and its validation).
Edits return new designs: :meth:`Design.with_values` substitutes element or
``.param`` values (a PCB's bill of materials, a sweep point),
:meth:`Design.with_packages` and :meth:`Design.with_tolerances` replace part
packages and tolerances.
"""

from __future__ import annotations

import fnmatch
from collections.abc import Mapping
from dataclasses import field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

from circuitlab.data_classes import dataclass
from circuitlab.design.adc import Adc
from circuitlab.design.board import Board
from circuitlab.design.targets import Measure, Spec, Target  # re-exported: defined apart for design.spec
from circuitlab.errors import DesignError, ValueParseError
from circuitlab.expressions import Expression
from circuitlab.netlist import registry
from circuitlab.netlist.circuit import Circuit
from circuitlab.netlist.elements import VoltageSource

__all__ = [
    "Tolerance",
    "ToleranceRule",
    "Measure",
    "Target",
    "Spec",
    "IoSpec",
    "FsrPart",
    "Parts",
    "ChecksConfig",
    "Design",
    "PACKAGE_RATINGS_W",
    "CHECK_OPTIONS",
    "CHECK_IDS",
]

#: Continuous power rating (W, at 70 °C) of thick-film chip resistors by package code.
#: 0508 is the wide-terminal ("reverse geometry") 0805 of the thesis PCB.
PACKAGE_RATINGS_W: dict[str, float] = {
    "0201": 0.05,
    "0402": 0.063,
    "0603": 0.1,
    "0508": 0.25,
    "0805": 0.125,
    "1206": 0.25,
    "1210": 0.5,
    "2010": 0.75,
    "2512": 1.0,
}

#: Check ids and their options with defaults (``[checks.<id>]`` tables in design.toml).
CHECK_OPTIONS: dict[str, dict[str, float]] = {
    "gbw": {"max_gain_error_db": 0.5},
    "slew": {"warn_fraction": 0.5},
    "output-swing": {"min_headroom_v": 1.0},
    "common-mode": {"min_margin_v": 0.5},
    "diode-drop": {"warn_loss": 0.1, "fail_loss": 0.5, "temperature_c": 27.0},
    "anti-alias": {"min_attenuation_db": 20.0},
    "nyquist": {"near_fraction": 0.5},
    "e-series": {"rtol": 1e-3},
    "fsr-current": {"limit_ma_per_cm2": 1.0},
    "power": {"derating": 0.5},
    "adc-noise": {"max_lsb": 0.5},
    "stability": {"min_damping_ratio": 0.05},
}
CHECK_IDS: tuple[str, ...] = tuple(CHECK_OPTIONS)


@dataclass(frozen=True)
class Tolerance:
    """A component tolerance.

    Attributes
    ----------
    relative
        Half-width as a fraction of the nominal value (``0.01`` for 1 %).
    distribution
        ``"gaussian"`` (the tolerance is ``sigmas`` standard deviations) or
        ``"uniform"`` (values spread evenly over ±tolerance).
    sigmas
        Standard deviations the tolerance spans for the Gaussian (3 by default).
    """

    relative: float
    distribution: str = "gaussian"
    sigmas: float = 3.0


@dataclass(frozen=True)
class ToleranceRule:
    """``pattern = tolerance`` from ``[tolerances]`` (glob on element or .param names).

    Attributes
    ----------
    pattern
        Glob or comma-separated list of globs (``"R*"``, ``"C2,C3"``).
    tolerance
        The members' own (independent) tolerance, or ``None`` for an entry
        that only adds a correlated part (``{ common = "3%" }``, ``{ tc = ... }``).
    common
        A deviation shared by all members (parts from one reel or batch):
        ``value = nominal * (1 + common) * (1 + own)``.  For a matched network
        (``ratio`` given) it is the network's absolute tolerance.
    tc
        Temperature coefficient (1/K) shared by all members; the design's
        ``temperature`` range gives the board temperature.
    ratio
        Matched network: the per-member ratio tolerance, which replaces the
        members' own tolerance (``tolerance`` must then be ``None``).
    """

    pattern: str
    tolerance: Tolerance | None
    common: Tolerance | None = None
    tc: float | None = None
    ratio: Tolerance | None = None

    def matches(self, name: str) -> bool:
        """Whether the element or ``.param`` ``name`` matches the glob (or one of the comma-separated globs)."""
        return any(fnmatch.fnmatchcase(name.upper(), part.strip().upper())
                   for part in self.pattern.split(",") if part.strip())

    @property
    def part_tolerance(self) -> Tolerance | None:
        """The tolerance a part of this entry is sold with: its own, or a network's absolute one."""
        if self.ratio is not None:
            return self.common
        return self.tolerance

    @property
    def is_group(self) -> bool:
        """Whether the entry correlates its members (common part, matched network or tc)."""
        return self.common is not None or self.tc is not None or self.ratio is not None


@dataclass(frozen=True)
class IoSpec:
    """``[io]``: input source, output node(s), envelope and sampled node, main analysis."""

    output: str
    input: str | None = None
    outputs: tuple[str, ...] = ()
    envelope: str | None = None
    sampled: str | None = None
    analysis: str = "ac"
    dc_param: str | None = None
    dc_range: tuple[float, float] | None = None

    @property
    def sampled_node(self) -> str:
        """The node the ADC samples (default: the envelope if any, else the output)."""
        return self.sampled or self.envelope or self.output


@dataclass(frozen=True)
class FsrPart:
    """``[parts.fsr]``: the FSR element and its active area."""

    element: str
    sensor: str
    active_area_cm2: float
    force_param: str
    max_force_n: float | None = None


@dataclass(frozen=True)
class Parts:
    """``[parts]``: op-amp and diode part numbers, FSR, off-board parts, packages."""

    opamps: Mapping[str, str] = field(default_factory=dict)
    diodes: Mapping[str, str] = field(default_factory=dict)
    fsr: FsrPart | None = None
    off_board: tuple[str, ...] = ()
    package: str = "0603"
    packages: Mapping[str, str] = field(default_factory=dict)
    #: instance -> macromodel whose measured figures it takes (circuitlab/design/macromodels.py)
    macromodels: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ChecksConfig:
    """``[checks]``: which checks run and their options."""

    run: tuple[str, ...] | None = None
    skip: tuple[str, ...] = ()
    options: Mapping[str, Mapping[str, float]] = field(default_factory=dict)

    def enabled(self, check_id: str) -> bool:
        """Whether check ``check_id`` runs: not in ``skip``, and in ``run`` when that is given."""
        if check_id in self.skip:
            return False
        return self.run is None or check_id in self.run


@dataclass(frozen=True, eq=False)
class Design:
    """A design: circuit, io, specification, tolerances, parts, series and checks.

    Load one with :func:`circuitlab.design.load_design`.

    Attributes
    ----------
    name, description
        From ``[design]``.
    folder
        The design folder.
    source
        Path of ``design.toml``.
    netlist_path
        Path of the netlist.
    circuit
        The circuit (with :attr:`values` substituted).
    values
        Substitutions applied with :meth:`with_values` (element or .param -> value).
    temperature
        ``[tolerances] temperature = [t_min, t_max]``: the board-temperature
        range (°C) over which temperature coefficients act, or ``None``.
    board
        ``[board]``: the PCB's packages and off-design parts (:mod:`circuitlab.design.board`).
    adc
        ``[adc]``: the converter sampling ``[io] sampled`` (:mod:`circuitlab.design.adc`), or ``None``.
    """

    name: str
    description: str
    folder: Path
    source: Path
    netlist_path: Path
    circuit: Circuit
    io: IoSpec
    spec: Spec
    tolerances: tuple[ToleranceRule, ...] = ()
    parts: Parts = field(default_factory=Parts)
    series: Mapping[str, str] = field(default_factory=dict)
    checks: ChecksConfig = field(default_factory=ChecksConfig)
    values: Mapping[str, Any] = field(default_factory=dict)
    temperature: tuple[float, float] | None = None
    board: Board = field(default_factory=Board)
    adc: Adc | None = None

    @property
    def input_files(self) -> tuple[Path, ...]:
        """Every file the design was read from, resolved: ``design.toml``, the netlist and its includes."""
        files = [Path(self.source).resolve(), Path(self.netlist_path).resolve()]
        files += [path for path in self.circuit.input_files if path not in files]
        return tuple(files)

    # -------------------------------------------------------------- edits
    def with_values(self, values: Mapping[str, Any] | None = None, /, **kwargs: Any) -> "Design":
        """A new design with element or ``.param`` values replaced (see :meth:`Circuit.with_values`)."""
        changes = dict(values or {})
        changes.update(kwargs)
        if not changes:
            return self
        circuit = self.circuit.with_values(changes)
        merged = {**self.values, **changes}
        return replace(self, circuit=circuit, values=merged)

    def with_packages(self, packages: Mapping[str, str]) -> "Design":
        """A new design with part packages replaced (``{"R6": "0805"}``)."""
        unknown = [p for p in packages.values() if p not in PACKAGE_RATINGS_W]
        if unknown:
            raise DesignError(f"unknown package {unknown[0]!r} (known: {', '.join(PACKAGE_RATINGS_W)})")
        parts = replace(self.parts, packages={**self.parts.packages, **{k.upper(): v for k, v in packages.items()}})
        return replace(self, parts=parts)

    def with_tolerances(self, tolerances: Mapping[str, Tolerance]) -> "Design":
        """A new design where the named elements get these tolerances (they take precedence)."""
        rules = tuple(ToleranceRule(name.upper(), tol) for name, tol in tolerances.items())
        return replace(self, tolerances=rules + self.tolerances)

    # ------------------------------------------------------------ lookups
    def tolerance_of(self, name: str) -> Tolerance | None:
        """Own tolerance of element or .param ``name``: exact names first, then globs in file order."""
        # own: a plain ``tolerance`` or a matched network's absolute ``common``; purely correlated
        # parts have none here (they are :meth:`groups_of`)
        return self._first_rule(name, lambda rule: rule.part_tolerance is not None, "part_tolerance")

    def own_tolerance_of(self, name: str) -> Tolerance | None:
        """Independent (own) tolerance of ``name`` for sampling: as :meth:`tolerance_of`, networks skipped."""
        return self._first_rule(name, lambda rule: rule.tolerance is not None, "tolerance")

    def _first_rule(self, name: str, wanted, attribute: str) -> Tolerance | None:
        key = name.upper()
        for rule in self.tolerances:
            if wanted(rule) and any(part.strip().upper() == key for part in rule.pattern.split(",")):
                return getattr(rule, attribute)
        if key in self.off_board:
            return None  # a sensor or in-package part takes only tolerances given by its own name
        for rule in self.tolerances:
            if wanted(rule) and rule.matches(name):
                return getattr(rule, attribute)
        return None

    def groups_of(self, name: str) -> tuple[ToleranceRule, ...]:
        """The ``[tolerances]`` entries that correlate ``name`` with other parts (reel, network, tc)."""
        return tuple(rule for rule in self.tolerances if rule.is_group and rule.matches(name))

    def series_of(self, name: str) -> str | None:
        """Declared E-series of element ``name`` (by name, else by its letter)."""
        key = name.upper()
        if key in self.series:
            return self.series[key]
        return self.series.get(key[:1])

    def package_of(self, name: str) -> str:
        """Package code of part ``name`` (default ``[parts] package``)."""
        return self.parts.packages.get(name.upper(), self.parts.package)

    def check_options(self, check_id: str) -> dict[str, float]:
        """Options of check ``check_id``: defaults updated by ``[checks.<id>]``."""
        return {**CHECK_OPTIONS[check_id], **self.checks.options.get(check_id, {})}

    @property
    def off_board(self) -> frozenset[str]:
        """Designators that are not PCB parts (inside a sensor, the sensor itself)."""
        names = {n.upper() for n in self.parts.off_board}
        if self.parts.fsr is not None:
            names.add(self.parts.fsr.element.upper())
        return frozenset(names)

    def board_parts(self) -> tuple[str, ...]:
        """Top-level designators a bill of materials lists (R, C, L, D, op-amps, subcircuits)."""
        names = []
        for element in self.circuit.elements:
            if registry.is_board_part(element) and element.name.upper() not in self.off_board:
                names.append(element.name)
        return tuple(names)

    def opamp_names(self) -> tuple[str, ...]:
        """Designators of the top-level library op-amps (``X`` instances), in netlist order."""
        return tuple(e.name for e in self.circuit.elements if registry.is_opamp(e))

    def diode_names(self) -> tuple[str, ...]:
        """Designators of the top-level rectifier diodes, in netlist order (precision-rectifier clamps left out)."""
        clamps = _clamp_diodes(self.circuit)
        return tuple(e.name for e in self.circuit.elements if registry.is_diode(e) and e.name not in clamps)

    # ---------------------------------------------------------- evaluation
    @cached_property
    def param_values(self) -> dict[str, float]:
        """Global ``.param`` values (numbers), in netlist order."""
        return _resolve_params(self.circuit)

    @cached_property
    def element_values(self) -> dict[str, Any]:
        """Primary value of every flat element by path (``R1``, ``X1.R2``), evaluated."""
        flat = self.linear_circuit().flatten(check=False)
        result: dict[str, Any] = {}
        for element in flat.elements:
            primary = element.element.primary_field
            if primary and primary in element.values:
                result[element.path] = element.values[primary]
        return result

    def formula_environment(self) -> dict[str, Any]:
        """Names a spec formula may use: ``.param`` names and element paths (elements win)."""
        env = dict(self.param_values)
        env.update(self.element_values)
        return env

    def linear_circuit(self, *, conducting_precision: bool = True) -> Circuit:
        """The circuit up to the rectifiers, for the linear analyses (designs/README.md, "Linear view of a design")."""
        # plain rectifier diodes are opened; a precision rectifier's diode is shorted when
        # conducting_precision is true, as its loop then makes the envelope follow the signal
        return _linear_view(self.circuit, conducting_precision=conducting_precision)

    def precision_rectifiers(self) -> dict[str, str]:
        """Diodes inside an op-amp's feedback loop: diode name -> op-amp name."""
        return _precision_rectifiers(self.circuit)

    def evaluate_spec(self):
        """Evaluate every ``[spec]`` target: see :func:`circuitlab.design.spec.evaluate_spec`."""
        from circuitlab.design.spec import evaluate_spec

        return evaluate_spec(self)


def _precision_rectifiers(circuit: Circuit) -> dict[str, str]:
    # a diode from an op-amp output whose cathode is that op-amp's inverting input (superdiode),
    # or reaches it through one resistor (superdiode with a feedback diode across the op-amp: the
    # resistor keeps the clamp loop from discharging the envelope)
    found = {}
    opamps = [e for e in circuit.elements if registry.is_opamp(e)]
    feedback = {frozenset(n.lower() for n in e.nodes) for e in circuit.elements if registry.is_a(e, registry.RESISTOR)}
    for element in circuit.elements:
        if not registry.is_diode(element):
            continue
        anode, cathode = (n.lower() for n in element.nodes)
        for opamp in opamps:
            _inp, inn, out = (n.lower() for n in opamp.nodes)
            if out == anode and (inn == cathode or frozenset((inn, cathode)) in feedback):
                found[element.name] = opamp.name
    return found


def _clamp_diodes(circuit: Circuit) -> set[str]:
    hosts = {circuit.element(name) for name in _precision_rectifiers(circuit).values()}
    found = set()
    for element in circuit.elements:
        if registry.is_diode(element):
            anode, cathode = (n.lower() for n in element.nodes)
            if any((anode, cathode) == (o.nodes[1].lower(), o.nodes[2].lower()) for o in hosts):
                found.add(element.name)
    return found


def _linear_view(circuit: Circuit, *, conducting_precision: bool = True) -> Circuit:
    if all(element.linear for element in circuit.elements) and all(
        element.linear for definition in circuit.subcircuits for element in definition.elements
    ):
        return circuit
    all_precision = _precision_rectifiers(circuit)
    precision = all_precision if conducting_precision else {}
    dropped: set[str] = set()
    if not conducting_precision:
        # the op-amp of an opened precision rectifier drives nothing but its diode: drop it too
        # (left in place it would sit open-loop and make the matrices ill-conditioned)
        for opamp_name in sorted(set(all_precision.values())):
            out = circuit.element(opamp_name).nodes[2].lower()
            users = [e for e in circuit.elements if out in (n.lower() for n in e.nodes)]
            if all(e.name == opamp_name or registry.is_diode(e) for e in users):
                dropped.add(opamp_name)
    elements = []
    for element in circuit.elements:
        if element.name in dropped:
            continue
        if element.name in precision:
            elements.append(VoltageSource(element.name, element.nodes, dc=Expression.constant(0.0),
                                          origin=element.origin))
        elif element.linear:
            elements.append(element)
    return replace(
        circuit,
        elements=tuple(elements),
        # inside a subcircuit the same rules, scope by scope: a precision rectifier in a channel (X3.D1)
        # conducts as at the top level, a plain one is opened
        subcircuits=tuple(
            replace(s, elements=_linear_view(Circuit(elements=s.elements),
                                             conducting_precision=conducting_precision).elements)
            for s in circuit.subcircuits
        ),
    )


def _resolve_params(circuit: Circuit) -> dict[str, float]:
    pending = {name.lower(): (name, expression) for name, expression in circuit.params}
    done: dict[str, float] = {}
    names = {key: name for key, (name, _) in pending.items()}
    visiting: list[str] = []

    def value_of(key: str) -> float:
        if key in done:
            return done[key]
        if key in visiting:
            raise ValueParseError(f"circular .param definitions: {' -> '.join(visiting + [key])}",
                                  source=circuit.source)
        visiting.append(key)
        name, expression = pending[key]
        env = {dep.lower(): value_of(dep.lower()) for dep in expression.names() if dep.lower() in pending}
        try:
            done[key] = expression.evaluate(env)
        except ValueParseError as error:
            raise error.located(source=circuit.source, element=f".param {name}") from None
        visiting.pop()
        return done[key]

    for key in pending:
        value_of(key)
    return {names[key]: value for key, value in done.items()}


def is_subcircuit_instance(element: Any) -> bool:  # small helper for the BOM validation
    return registry.is_subcircuit(element)
