"""Tolerance specifications, correlated groups and reproducible sampling.

A :class:`ToleranceSet` says how the parts of a circuit vary; resolving it
against a circuit (:meth:`ToleranceSet.resolve`) gives a
:class:`ResolvedTolerances`: the toleranced element paths, their nominal
values and a sampler that draws *factors* ``value / nominal`` of shape
``(n, k)``.

Matching rules
--------------
* A pattern (``R*``, ``C1``, ``X1.R2``, ``X*.R?``) uses shell wildcards,
  case-insensitively.  Without a dot it matches top-level designators only;
  with a dot it matches full subcircuit paths.
* Every element that has a value (R, C, L, E, G, F, H, V, I) can be matched.
* A name without wildcards beats a pattern; otherwise the later entry wins.
* An entry that matches nothing is an error.

Correlation
-----------
* :class:`SameReel` — members share one common deviation (parts from one reel
  or batch) on top of their own tolerance:
  ``value = nominal * (1 + common) * (1 + individual)``.
* :class:`MatchedNetwork` — a resistor network: a common absolute deviation
  and a small per-element *ratio* deviation that replaces the members' own
  tolerances: ``value = nominal * (1 + absolute) * (1 + ratio_i)``.
* :class:`TemperatureCoefficient` — members share a temperature coefficient
  ``tc`` (1/K); with the set's ``temperature=(t_min, t_max)`` one board
  temperature ``T`` per sample is drawn uniformly and every member is
  multiplied by ``1 + tc * (T - 25 °C)``.

Physical values
---------------
Resistors, capacitors and inductors never get a value ``<= 0``: a sample in
which any of them would is redrawn from the same random stream (rejection),
so the distribution is conditioned on physical values.  The number of redrawn
samples is counted.  With tolerances below ~30 % (3 sigma) this never happens
in practice.

Reproducibility
---------------
Samples are drawn in fixed blocks of :data:`RANDOM_BLOCK` samples; block
``b`` uses the stream ``SeedSequence(seed, spawn_key=(b,))`` (the ``b``-th
child of ``SeedSequence(seed).spawn``).  Sample ``i`` therefore depends only
on ``seed`` and ``i``: not on ``n``, the evaluation chunk size or the executor.
"""

from __future__ import annotations

import fnmatch
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import field, replace
from typing import Any

import numpy as np

from circuitlab.data_classes import dataclass
from circuitlab.tolerance.distributions import (
    Custom,
    Distribution,
    ToleranceError,
    make_distribution,
    parse_tolerance,
)

__all__ = [
    "RANDOM_BLOCK",
    "Tolerance",
    "SameReel",
    "MatchedNetwork",
    "TemperatureCoefficient",
    "ToleranceSet",
    "ResolvedTolerances",
    "tolerances_from_mapping",
    "parse_tolerance_option",
    "parse_tolerance_entry",
    "ENTRY_KEYS",
    "block_generator",
]

#: samples per random-stream block (fixed: changing it changes the samples)
RANDOM_BLOCK = 8192
POSITIVE_LETTERS = frozenset("RCL")
REFERENCE_TEMPERATURE = 25.0


def block_generator(seed: int, block: int) -> np.random.Generator:
    """PCG64 of ``SeedSequence(seed, spawn_key=(block,))``: each block its own stream, whatever the chunking.

    Parameters
    ----------
    seed, block
        Master seed of the run; index of the block of samples.

    Examples
    --------
    >>> block_generator(1, 0).random() == block_generator(1, 0).random() != block_generator(1, 1).random()
    True
    """
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(block,))))


def _patterns(pattern: str | Sequence[str]) -> tuple[str, ...]:
    if isinstance(pattern, str):
        items = tuple(p.strip() for p in pattern.split(",") if p.strip())
    else:
        items = tuple(str(p).strip() for p in pattern)
    if not items:
        raise ToleranceError("empty element pattern")
    return items


def _is_exact(pattern: str) -> bool:
    return not any(ch in pattern for ch in "*?[")


def _matches(pattern: str, path: str) -> bool:
    if "." not in pattern and "." in path:
        return False
    return fnmatch.fnmatchcase(path.lower(), pattern.lower())


@dataclass(frozen=True)
class Tolerance:
    """An individual tolerance for the elements matching ``pattern``.

    Examples
    --------
    >>> from circuitlab.tolerance.distributions import Gaussian
    >>> Tolerance("R*", Gaussian(0.01)).pattern
    'R*'
    """

    pattern: str
    distribution: Distribution

    def __post_init__(self) -> None:
        if not isinstance(self.distribution, Distribution):
            raise ToleranceError(f"{self.pattern}: distribution must be a Distribution "
                                 f"(got {type(self.distribution).__name__})")


@dataclass(frozen=True)
class SameReel:
    """Parts from one reel: a common deviation shared by all members."""

    pattern: str | tuple[str, ...]
    common: Distribution


@dataclass(frozen=True)
class MatchedNetwork:
    """A matched network: common ``absolute`` deviation plus per-member ``ratio`` deviation.

    The ratio of two members then varies by about ``sqrt(2)`` times the ratio
    deviation (for independent Gaussian ratio parts).  Members' own
    :class:`Tolerance` entries are replaced by ``ratio``.
    """

    pattern: str | tuple[str, ...]
    ratio: Distribution
    absolute: Distribution | None = None


@dataclass(frozen=True)
class TemperatureCoefficient:
    """Members drift by ``tc`` (1/K, e.g. ``100e-6`` for 100 ppm/K) with the board temperature."""

    pattern: str | tuple[str, ...]
    tc: float

    def __post_init__(self) -> None:
        if not math.isfinite(float(self.tc)):
            raise ToleranceError(f"temperature coefficient must be finite (got {self.tc!r})")


Item = Tolerance | SameReel | MatchedNetwork | TemperatureCoefficient


@dataclass(frozen=True)
class ToleranceSet:
    """How the parts of a circuit vary.

    Parameters
    ----------
    items
        :class:`Tolerance`, :class:`SameReel`, :class:`MatchedNetwork` and
        :class:`TemperatureCoefficient` entries.
    temperature
        ``(t_min, t_max)`` in °C: range of the board temperature, drawn
        uniformly per sample (needed by temperature coefficients).
    reference_temperature
        Temperature at which values are nominal (25 °C).
    off_board
        Upper-case element paths that glob patterns never reach (a sensor such as
        the FSR is not a board part: ``"R*"`` must not give it a resistor's
        tolerance); an exact name still does.

    Examples
    --------
    >>> from circuitlab.tolerance.distributions import Gaussian, Uniform
    >>> tolerances = ToleranceSet([Tolerance("R*", Gaussian(0.01)), Tolerance("C*", Uniform(0.05))])
    >>> len(tolerances.items)
    2
    """

    items: tuple[Item, ...] = ()
    temperature: tuple[float, float] | None = None
    reference_temperature: float = REFERENCE_TEMPERATURE
    off_board: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        object.__setattr__(self, "items", tuple(self.items))
        for item in self.items:
            if not isinstance(item, (Tolerance, SameReel, MatchedNetwork, TemperatureCoefficient)):
                raise ToleranceError(f"not a tolerance entry: {item!r}")
        if self.temperature is not None:
            low, high = (float(t) for t in self.temperature)
            if not (math.isfinite(low) and math.isfinite(high) and low <= high):
                raise ToleranceError(f"temperature range must be (t_min, t_max) with t_min <= t_max "
                                     f"(got {self.temperature!r})")
            object.__setattr__(self, "temperature", (low, high))
        if self.temperature is None and any(isinstance(i, TemperatureCoefficient) for i in self.items):
            raise ToleranceError("temperature coefficients need a board temperature range: "
                                 "--temperature T_MIN:T_MAX, temperature = [t_min, t_max] in design.toml's "
                                 "[tolerances], or ToleranceSet(..., temperature=(t_min, t_max))")

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any], **options: Any) -> "ToleranceSet":
        """Same as :func:`tolerances_from_mapping`."""
        return tolerances_from_mapping(mapping, **options)

    def __add__(self, other: "ToleranceSet") -> "ToleranceSet":
        return ToleranceSet(self.items + other.items,
                            temperature=other.temperature or self.temperature,
                            reference_temperature=self.reference_temperature,
                            off_board=self.off_board | other.off_board)

    def resolve(self, circuit: Any) -> "ResolvedTolerances":
        """Match the entries against ``circuit`` (a Circuit or FlatCircuit).

        Patterns are matched against element paths first; a pattern that
        matches no element is tried against the circuit's ``.param`` names
        (``VS = "2%"`` tolerances a supply set by ``.param VS=...``).
        """
        if hasattr(circuit, "flatten"):
            flat = circuit.flatten()
            source_circuit = circuit
        else:
            flat = circuit
            source_circuit = circuit.circuit
        candidates = [f for f in flat.elements if f.element.primary_field is not None]
        paths = [f.path for f in candidates]
        parameters = _parameter_values(source_circuit)
        parameter_names = list(parameters)
        names = paths + parameter_names  # index >= len(paths): a .param

        def members(pattern: str | Sequence[str], what: str) -> list[int]:
            found: list[int] = []
            for single in _patterns(pattern):
                hits = [i for i, p in enumerate(paths) if _matches(single, p)
                        and (_is_exact(single) or p.upper() not in self.off_board)]
                if not hits and "." not in single:
                    hits = [len(paths) + i for i, p in enumerate(parameter_names)
                            if fnmatch.fnmatchcase(p.lower(), single.lower())]
                if not hits:
                    listing = ", ".join(names[:16]) + (" ..." if len(names) > 16 else "")
                    raise ToleranceError(f"{what} {single!r} matches no element or .param of the "
                                         f"circuit (known: {listing})")
                found += [h for h in hits if h not in found]
            return found

        individual: dict[int, tuple[tuple[int, int], Distribution]] = {}
        for order, item in enumerate(self.items):
            if isinstance(item, Tolerance):
                for single in _patterns(item.pattern):
                    priority = (1 if _is_exact(single) else 0, order)
                    for index in members(single, "tolerance pattern"):
                        if index not in individual or individual[index][0] <= priority:
                            individual[index] = (priority, item.distribution)
        commons: list[tuple[tuple[int, ...], Distribution]] = []
        temperature_groups: list[tuple[tuple[int, ...], float]] = []
        for item in self.items:
            if isinstance(item, SameReel):
                commons.append((tuple(members(item.pattern, "reel pattern")), item.common))
            elif isinstance(item, MatchedNetwork):
                group = tuple(members(item.pattern, "network pattern"))
                for index in group:
                    individual[index] = ((2, 0), item.ratio)
                if item.absolute is not None:
                    commons.append((group, item.absolute))
            elif isinstance(item, TemperatureCoefficient):
                temperature_groups.append((tuple(members(item.pattern, "tempco pattern")), float(item.tc)))
        used = sorted(set(individual) | {i for g, _ in commons for i in g}
                      | {i for g, _ in temperature_groups for i in g})
        if not used:
            raise ToleranceError("no element is toleranced")
        position = {index: k for k, index in enumerate(used)}
        nominal = []
        letters = []
        distributions: list[Distribution | None] = []
        for index in used:
            if index < len(paths):
                flat_element = candidates[index]
                value = flat_element.values[flat_element.element.primary_field]
                letter = flat_element.element.letter
            else:
                value = parameters[names[index]]
                letter = "param"
            if np.ndim(value) != 0:
                raise ToleranceError("nominal values must be numbers (resolve against the nominal "
                                     "circuit)", element=names[index])
            value = float(value)
            if value == 0 or not math.isfinite(value):
                raise ToleranceError(f"cannot apply a relative tolerance to the value {value!r}",
                                     element=names[index])
            nominal.append(value)
            letters.append(letter)
            distribution = individual.get(index, (None, None))[1]
            if isinstance(distribution, Custom) and distribution.kind == "value":
                distribution = replace(distribution, nominal=value)
            distributions.append(distribution)
        resolved_commons = tuple((tuple(position[i] for i in g), d) for g, d in commons)
        resolved_temperature = tuple((tuple(position[i] for i in g), tc) for g, tc in temperature_groups)
        _check_physical([names[i] for i in used], letters, nominal, distributions, resolved_commons,
                        resolved_temperature, self.temperature, self.reference_temperature)
        return ResolvedTolerances(
            paths=tuple(names[i] for i in used),
            nominal=np.array(nominal),
            letters=tuple(letters),
            individual=tuple(distributions),
            commons=resolved_commons,
            temperature_groups=resolved_temperature,
            temperature=self.temperature,
            reference_temperature=self.reference_temperature,
        )


_UNITS = {"R": "Ω", "C": "F", "L": "H"}
_ADVICE = ("use a tolerance below 100 % or the lognormal law (--dist lognormal, "
           "distribution = \"lognormal\"), which stays positive at any width")


def _check_physical(paths: Sequence[str], letters: Sequence[str], nominal: Sequence[float],
                    individual: Sequence[Distribution | None],
                    commons: Sequence[tuple[tuple[int, ...], Distribution]],
                    temperature_groups: Sequence[tuple[tuple[int, ...], float]],
                    temperature: tuple[float, float] | None, reference: float) -> None:
    """Refuse bounded laws that make a resistor, capacitor or inductor reach ``value <= 0``.

    Such a law cannot be sampled as stated (redrawing would change it into
    another law), so it is an error naming the element and the law, before
    anything is evaluated.  Unbounded Gaussians are allowed (redrawn).
    """
    from circuitlab.values import format_engineering

    positive = [j for j, letter in enumerate(letters) if letter in POSITIVE_LETTERS and nominal[j] > 0]

    def reaches(law: str, j: int, limit: float) -> ToleranceError:
        value = format_engineering(nominal[j], _UNITS.get(letters[j], ""))
        what = "zero" if limit == 0 else "negative values"
        return ToleranceError(f"{law} of {value} reaches {what}; {_ADVICE}", element=paths[j])

    for j in positive:
        law = individual[j]
        if law is not None and law.reaches_nonpositive():
            raise reaches(_law_text(law), j, 1.0 - law.bound)
    for group, law in commons:
        for j in group:
            if j in positive and law.reaches_nonpositive():
                raise reaches(f"the common deviation {_law_text(law)}", j, 1.0 - law.bound)
    if temperature is not None:
        for group, tc in temperature_groups:
            drift = min(1 + tc * (temperature[0] - reference), 1 + tc * (temperature[1] - reference))
            for j in group:
                if j in positive and drift <= 0:
                    value = format_engineering(nominal[j], _UNITS.get(letters[j], ""))
                    raise ToleranceError(
                        f"temperature coefficient {tc * 1e6:g} ppm/K over {temperature[0]:g}..{temperature[1]:g} °C "
                        f"takes {value} to {drift * 100:.3g} % of its value (<= 0); check the tc and the range",
                        element=paths[j])


def _law_text(law: Distribution) -> str:
    """``uniform ±150 %``: the law as the refusal names it."""
    bound = getattr(law, "tolerance", law.bound)
    name = {"Uniform": "uniform", "TruncatedGaussian": "truncated gauss"}.get(type(law).__name__,
                                                                            law.describe())
    return f"{name} ±{bound * 100:g} %"


def _parameter_values(circuit: Any) -> dict[str, Any]:
    """Top-level ``.param`` values by their spelling in the netlist."""
    if not getattr(circuit, "params", None):
        return {}
    from circuitlab.netlist.evaluation import ValueEvaluator

    env = ValueEvaluator("numeric").resolve(circuit.params, {}, {}, "")
    return {name: env[name.lower()] for name, _ in circuit.params}


@dataclass(frozen=True)
class ResolvedTolerances:
    """Tolerances matched to one circuit; draws factors ``value / nominal``.

    Attributes
    ----------
    paths
        Toleranced element paths, in circuit order; column ``j`` of every
        factor array belongs to ``paths[j]``.
    nominal
        Nominal values, shape ``(k,)``.
    letters
        SPICE letters of the elements (``R``, ``C`` ...).
    individual
        Per-element distribution (``None``: no individual part).
    commons
        ``(member columns, distribution)`` of each shared deviation.
    temperature_groups
        ``(member columns, tc)`` of each temperature coefficient.
    """

    paths: tuple[str, ...]
    nominal: np.ndarray
    letters: tuple[str, ...]
    individual: tuple[Distribution | None, ...]
    commons: tuple[tuple[tuple[int, ...], Distribution], ...] = ()
    temperature_groups: tuple[tuple[tuple[int, ...], float], ...] = ()
    temperature: tuple[float, float] | None = None
    reference_temperature: float = REFERENCE_TEMPERATURE
    block_size: int = field(default=RANDOM_BLOCK)

    @property
    def size(self) -> int:
        """Number of toleranced elements."""
        return len(self.paths)

    # ----------------------------------------------------------- sampling
    def _draw(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """Factors of ``size`` samples, laid out ``(k, size)`` (one contiguous row per element)."""
        factors = np.empty((self.size, size))
        for column, distribution in enumerate(self.individual):
            if distribution is not None:
                distribution.fill_factors(rng, factors[column])
            else:
                factors[column] = 1.0
        for group, distribution in self.commons:
            common = 1.0 + distribution.sample(rng, size)
            for column in group:
                factors[column] *= common
        if self.temperature_groups:
            low, high = self.temperature  # type: ignore[misc]
            delta = rng.uniform(low, high, size) - self.reference_temperature
            for group, tc in self.temperature_groups:
                drift = 1.0 + tc * delta
                for column in group:
                    factors[column] *= drift
        return factors

    def _positive_columns(self) -> list[int]:
        return [j for j, letter in enumerate(self.letters)
                if letter in POSITIVE_LETTERS and self.nominal[j] > 0]

    def sample_block(self, seed: int, block: int) -> tuple[np.ndarray, int]:
        """Factors of block ``block`` (shape ``(k, block_size)``) and the number of redraws in it."""
        factors, redraws = self._sample_block(seed, block)
        return factors, int(redraws.sum())

    def _sample_block(self, seed: int, block: int) -> tuple[np.ndarray, np.ndarray]:
        """Factors of block ``block`` and, per sample, how often it was redrawn."""
        rng = block_generator(seed, block)
        factors = self._draw(rng, self.block_size)
        positive = self._positive_columns()
        redraws = np.zeros(self.block_size, dtype=np.int64)
        if positive:
            for _attempt in range(100):
                bad = np.nonzero(np.any(factors[positive] <= 0, axis=0))[0]
                if bad.size == 0:
                    break
                redraws[bad] += 1
                factors[:, bad] = self._draw(rng, bad.size)
            else:
                raise ToleranceError("tolerances so wide that resistor, capacitor or inductor values still "
                                     "came out <= 0 after 100 redraws; use a narrower tolerance or the "
                                     "lognormal law (--dist lognormal)")
        return factors, redraws

    def sample(self, seed: int, start: int, stop: int) -> tuple[np.ndarray, int]:
        """Factors of samples ``start .. stop - 1`` and the number of redraws they took.

        The factors have shape ``(stop - start, k)`` (a transposed view of a
        ``(k, n)`` array, so each element's samples are contiguous).  A sample
        whose R, C or L value came out ``<= 0`` is redrawn; the count covers
        exactly these samples, so it does not depend on the chunking either.
        """
        if stop <= start:
            return np.ones((self.size, 0)).T, 0
        size = self.block_size
        pieces = []
        redrawn = 0
        for block in range(start // size, (stop - 1) // size + 1):
            factors, redraws = self._sample_block(seed, block)
            lo = max(start - block * size, 0)
            hi = min(stop - block * size, size)
            redrawn += int(redraws[lo:hi].sum())
            pieces.append(factors[:, lo:hi])
        joined = pieces[0] if len(pieces) == 1 else np.concatenate(pieces, axis=1)
        return np.ascontiguousarray(joined).T, redrawn

    def values(self, factors: np.ndarray) -> dict[str, np.ndarray]:
        """``{path: nominal * factor}`` for :meth:`Circuit.flatten` ``values=``."""
        factors = np.asarray(factors, dtype=float)
        return {path: self.nominal[j] * factors[..., j] for j, path in enumerate(self.paths)}

    # ------------------------------------------------------- worst-case data
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lowest and highest factor of every element (all parts at their limits)."""
        low = np.ones(self.size)
        high = np.ones(self.size)
        for column, distribution in enumerate(self.individual):
            if distribution is not None:
                low_factor, high_factor = distribution.factor_range
                low[column] *= low_factor
                high[column] *= high_factor
        for group, distribution in self.commons:
            low_factor, high_factor = distribution.factor_range
            for column in group:
                low[column] *= low_factor
                high[column] *= high_factor
        if self.temperature_groups:
            t_low, t_high = self.temperature  # type: ignore[misc]
            for group, tc in self.temperature_groups:
                drift = sorted((1 + tc * (t_low - self.reference_temperature),
                                1 + tc * (t_high - self.reference_temperature)))
                for column in group:
                    low[column] *= drift[0]
                    high[column] *= drift[1]
        return low, high

    def mean_factors(self) -> np.ndarray:
        """Mean factor of every element (1 except for temperature drift around a non-central range)."""
        mean = np.ones(self.size)
        if self.temperature_groups:
            t_low, t_high = self.temperature  # type: ignore[misc]
            middle = 0.5 * (t_low + t_high) - self.reference_temperature
            for group, tc in self.temperature_groups:
                for column in group:
                    mean[column] *= 1 + tc * middle
        return mean

    def covariance(self) -> np.ndarray:
        """First-order covariance of the relative deviations, shape ``(k, k)``."""
        covariance = np.zeros((self.size, self.size))
        for column, distribution in enumerate(self.individual):
            if distribution is not None:
                covariance[column, column] += distribution.std ** 2
        for group, distribution in self.commons:
            index = np.array(group)
            covariance[np.ix_(index, index)] += distribution.std ** 2
        if self.temperature_groups:
            t_low, t_high = self.temperature  # type: ignore[misc]
            variance = (t_high - t_low) ** 2 / 12.0
            tc = np.zeros(self.size)
            for group, value in self.temperature_groups:
                tc[list(group)] += value
            covariance += np.outer(tc, tc) * variance
        return covariance

    def describe(self) -> list[dict[str, Any]]:
        """One row per element: path, nominal, distribution and bounds."""
        low, high = self.bounds()
        rows = []
        for j, path in enumerate(self.paths):
            parts = []
            if self.individual[j] is not None:
                parts.append(self.individual[j].describe())
            for group, distribution in self.commons:
                if j in group:
                    parts.append(f"common {distribution.describe()}")
            for group, tc in self.temperature_groups:
                if j in group:
                    parts.append(f"tc {tc * 1e6:g} ppm/K")
            rows.append({"element": path, "nominal": float(self.nominal[j]),
                         "distribution": "; ".join(parts) or "none",
                         "low": float(low[j]), "high": float(high[j])})
        return rows


# ----------------------------------------------------------- mapping input
def parse_tolerance_option(text: str, *, distribution: str = "gauss", sigmas: float = 3.0) -> Tolerance:
    """A CLI option ``NAME=PCT%`` (path, glob or ``.param``) as a :class:`Tolerance` (groups: :func:`parse_tolerance_entry`).

    Parameters
    ----------
    text
        ``PATTERN=TOLERANCE`` (:func:`circuitlab.tolerance.distributions.parse_tolerance`).
    distribution, sigmas
        As for :func:`~circuitlab.tolerance.distributions.make_distribution`.

    Examples
    --------
    >>> parse_tolerance_option("R*=1%")
    Tolerance(pattern='R*', distribution=Gaussian(tolerance=0.01, sigmas=3.0))
    """
    name, separator, value = str(text).partition("=")
    if not separator or not name.strip() or not value.strip():
        raise ToleranceError(f"tolerance option {text!r} is not NAME=PCT% (e.g. R*=1%)")
    return Tolerance(name.strip(), make_distribution(distribution, value.strip(), sigmas=sigmas))


#: keys of a ``--tol`` entry (and of a mapping table): see :func:`parse_tolerance_entry`
ENTRY_KEYS = ("tolerance", "common", "ratio", "tc", "dist", "distribution", "sigmas")


def parse_tolerance_entry(text: str, *, distribution: str = "gauss", sigmas: float = 3.0) -> tuple[Item, ...]:
    """A CLI ``--tol`` entry, with correlated parts, as tolerance entries.

    Syntax: ``PATTERN=SPEC`` where ``PATTERN`` is an element, glob or list
    (``C*``, ``R2,R3``) and ``SPEC`` is comma-separated: an optional bare
    tolerance first, then ``key=value`` items:

    * ``tolerance=5%`` — the members' own (independent) tolerance;
    * ``common=3%`` — a deviation all members share (one reel): :class:`SameReel`;
    * ``ratio=0.05%`` — a matched network: the per-member ratio tolerance
      replaces the own one, ``common`` is then the network's absolute
      tolerance: :class:`MatchedNetwork`;
    * ``tc=-750ppm`` — a shared temperature coefficient (per K; needs a
      temperature range, ``--temperature T_MIN:T_MAX``): :class:`TemperatureCoefficient`;
    * ``dist=uniform``, ``sigmas=2`` — the law of this entry (default the
      ``distribution`` and ``sigmas`` given).

    Parameters
    ----------
    text
        The entry, e.g. ``"C*=5%,common=3%,tc=-750ppm"`` or ``"R2,R3=ratio=0.05%,common=1%"``.
    distribution, sigmas
        Defaults for the entry's law.

    Returns
    -------
    tuple
        The entries, in the order tolerance, common/network, tc.

    Examples
    --------
    >>> [type(item).__name__ for item in parse_tolerance_entry("C*=5%,common=3%,tc=-750ppm")]
    ['Tolerance', 'SameReel', 'TemperatureCoefficient']
    >>> network = parse_tolerance_entry("R2,R3=ratio=0.05%,common=1%")[0]
    >>> network.pattern, network.ratio.tolerance, network.absolute.tolerance
    ('R2,R3', 0.0005, 0.01)
    """
    text = str(text)
    pattern, separator, rest = text.partition("=")
    pattern = pattern.strip()
    if not separator or not pattern or not rest.strip():
        raise ToleranceError(f"tolerance option {text!r} is not NAME=PCT% (e.g. R*=1%, "
                             "C*=5%,common=3%, R2,R3=ratio=0.05%,common=1%)")
    table: dict[str, str] = {}
    for position, item in enumerate(part.strip() for part in rest.split(",")):
        if not item:
            raise ToleranceError(f"tolerance option {text!r}: empty item")
        key, equals, value = item.partition("=")
        if not equals:
            if position:
                raise ToleranceError(f"tolerance option {text!r}: {item!r} is not key=value (keys: "
                                     f"{', '.join(ENTRY_KEYS)}); only the first item may be a bare tolerance")
            key, value = "tolerance", item
        key, value = key.strip().lower(), value.strip()
        if key == "dist":
            key = "distribution"
        if key not in ENTRY_KEYS:
            raise ToleranceError(f"tolerance option {text!r}: unknown key {key!r} (keys: {', '.join(ENTRY_KEYS)})")
        if key in table:
            raise ToleranceError(f"tolerance option {text!r}: {key} given twice")
        table[key] = value
    try:
        return tuple(_mapping_items({pattern: table}, distribution=distribution, sigmas=sigmas)[0])
    except ToleranceError as error:
        raise ToleranceError(f"tolerance option {text!r}: {error.message}") from None


def _parse_tc(value: Any, pattern: str) -> float:
    from circuitlab.design.schema import parse_tc

    tc = parse_tc(value)
    if tc is None:
        raise ToleranceError(f"{pattern}: cannot read the temperature coefficient {value!r} "
                             "(use e.g. -750ppm, 100ppm/K or a number in 1/K)")
    return tc


def tolerances_from_mapping(
    mapping: Mapping[str, Any],
    *,
    distribution: str = "gauss",
    sigmas: float = 3.0,
) -> ToleranceSet:
    """A :class:`ToleranceSet` from a plain mapping (the ``[tolerances]`` table of design.toml).

    Parameters
    ----------
    mapping
        ``{pattern: spec}`` where ``spec`` is a tolerance (``"1%"``,
        ``"50ppm"`` or a fraction), a distribution object (``Uniform(0.05)``,
        ``Custom(sampler)``) or a table with keys ``tolerance``,
        ``distribution`` (``gauss``, ``uniform``, ``truncated_gauss``),
        ``sigmas``, ``common`` (a tolerance shared by all matched elements:
        same reel), ``ratio`` (a matched network: the per-member ratio
        tolerance replaces the own one, ``common`` is the network's absolute
        tolerance) and ``tc`` (temperature coefficient in 1/K or as
        ``"-750ppm"``, ``"100ppm/K"``).  The reserved key ``temperature``
        gives the board-temperature range ``[t_min, t_max]`` in °C.
    distribution, sigmas
        Defaults for entries that do not name a distribution.

    Examples
    --------
    >>> t = tolerances_from_mapping({"R*": "1%", "C*": {"tolerance": "5%", "distribution": "uniform"}})
    >>> [type(item.distribution).__name__ for item in t.items]
    ['Gaussian', 'Uniform']
    """
    items, temperature = _mapping_items(mapping, distribution=distribution, sigmas=sigmas)
    return ToleranceSet(tuple(items), temperature=temperature)


def _mapping_items(mapping: Mapping[str, Any], *, distribution: str,
                   sigmas: float) -> tuple[list[Item], tuple[float, float] | None]:
    items: list[Item] = []
    temperature = None
    known = {"tolerance", "distribution", "sigmas", "common", "tc", "ratio"}
    for pattern, spec in mapping.items():
        if str(pattern).lower() == "temperature":
            try:
                low, high = (float(t) for t in spec)
            except (TypeError, ValueError):
                raise ToleranceError(f"temperature must be [t_min, t_max] in °C (got {spec!r})") from None
            temperature = (low, high)
            continue
        if isinstance(spec, Distribution):  # Uniform(0.05), Custom(sampler) ... given directly
            items.append(Tolerance(pattern, spec))
        elif isinstance(spec, Mapping):
            unknown = set(spec) - known
            if unknown:
                raise ToleranceError(f"{pattern}: unknown tolerance keys {', '.join(sorted(unknown))} "
                                     f"(known: {', '.join(sorted(known))})")
            name = spec.get("distribution", distribution)
            try:
                k = float(spec.get("sigmas", sigmas))
            except (TypeError, ValueError):
                raise ToleranceError(f"{pattern}: sigmas must be a number (got {spec['sigmas']!r})") from None
            if "ratio" in spec and "tolerance" in spec:
                raise ToleranceError(f"{pattern}: a matched network's ratio replaces its members' own "
                                     "tolerance: give ratio (and common as the absolute tolerance), not tolerance")
            if "tolerance" in spec:
                items.append(Tolerance(pattern, make_distribution(name, spec["tolerance"], sigmas=k)))
            if "ratio" in spec:
                absolute = make_distribution(name, spec["common"], sigmas=k) if "common" in spec else None
                items.append(MatchedNetwork(pattern, make_distribution(name, spec["ratio"], sigmas=k), absolute))
            elif "common" in spec:
                items.append(SameReel(pattern, make_distribution(name, spec["common"], sigmas=k)))
            if "tc" in spec:
                items.append(TemperatureCoefficient(pattern, _parse_tc(spec["tc"], pattern)))
            if not ({"tolerance", "common", "tc", "ratio"} & set(spec)):
                raise ToleranceError(f"{pattern}: give at least one of tolerance, common, ratio, tc")
        else:
            items.append(Tolerance(pattern, make_distribution(distribution, spec, sigmas=sigmas)))
    return items, temperature


def as_tolerance_set(tolerances: Any) -> ToleranceSet:
    """Accept a ToleranceSet, a mapping, or an iterable of entries."""
    if isinstance(tolerances, ToleranceSet):
        return tolerances
    if isinstance(tolerances, Mapping):
        return tolerances_from_mapping(tolerances)
    if isinstance(tolerances, (Tolerance, SameReel, MatchedNetwork, TemperatureCoefficient)):
        return ToleranceSet((tolerances,))
    if isinstance(tolerances, Iterable) and not isinstance(tolerances, (str, bytes)):
        return ToleranceSet(tuple(tolerances))
    raise ToleranceError(f"cannot use {type(tolerances).__name__} as tolerances "
                         "(give a ToleranceSet, a mapping like {'R*': '1%'} or a list of entries)")
