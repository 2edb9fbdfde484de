"""Distributions of component deviations.

Every distribution draws *relative deviations* ``d`` (a part's value is
``nominal * (1 + d)``) from an explicit :class:`numpy.random.Generator`, and
knows the two numbers the worst-case analyses need: its standard deviation and
its worst-case half-range (``bound``).

=====================  ===============================================  ==========
distribution           deviation                                        ``bound``
=====================  ===============================================  ==========
``Uniform(t)``         uniform in ``[-t, +t]``                          ``t``
``Gaussian(t, k)``     normal, ``sigma = t / k`` (``k = 3``), unbounded  ``t``
``TruncatedGaussian``  normal with ``sigma = t / k`` cut at ``±t``      ``t``
``LogNormal(t, k)``    ``ln(1 + d)`` normal, ``sigma = ln(1 + t) / k``  ``t``
                       (factor within ``[1/(1+t), 1+t]`` at k sigma;
                       never <= 0, for any width)
``Custom(f)``          ``f(rng, size)``: deviations or values           given
=====================  ===============================================  ==========

A bounded law reaches ``value <= 0`` when its half-range is 100 % or more
(``Uniform(1.5)`` spans -50 % .. 250 % of the nominal);
:meth:`Distribution.reaches_nonpositive` says so, and resolving such a
tolerance on a resistor, capacitor or inductor is refused
(:meth:`circuitlab.tolerance.sampling.ToleranceSet.resolve`).  An unbounded
Gaussian is allowed: samples with a value ``<= 0`` are redrawn.

Examples
--------
>>> import numpy as np
>>> d = Gaussian(0.01).sample(np.random.default_rng(0), 100000)
>>> round(float(d.std()) * 300, 1)   # sigma = 1 % / 3
1.0
>>> parse_tolerance("5%"), parse_tolerance("100ppm"), parse_tolerance("0.02")
(0.05, 0.0001, 0.02)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

# one tolerance reader for the whole toolkit (its rule: circuitlab.tolerance_text)
from circuitlab.data_classes import dataclass
from circuitlab.tolerance_text import ToleranceError, parse_tolerance

__all__ = [
    "ToleranceError",
    "Distribution",
    "Uniform",
    "Gaussian",
    "TruncatedGaussian",
    "LogNormal",
    "Custom",
    "parse_tolerance",
    "make_distribution",
    "DISTRIBUTION_NAMES",
]


@dataclass(frozen=True)
class Distribution:
    """Base class: relative deviations of a part value."""

    @property
    def bound(self) -> float:
        """Worst-case half-range of the deviation (used by corners and EVA)."""
        raise NotImplementedError

    @property
    def std(self) -> float:
        """Standard deviation of the relative deviation (used by linear propagation)."""
        raise NotImplementedError

    def sample(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """``size`` relative deviations drawn from ``rng``."""
        raise NotImplementedError

    def describe(self) -> str:
        """Short human-readable form, e.g. ``'gauss 1% (3 sigma)'``."""
        raise NotImplementedError

    @property
    def factor_range(self) -> tuple[float, float]:
        """Lowest and highest factor ``value / nominal`` of the worst case: ``(1 - bound, 1 + bound)``."""
        return (1.0 - self.bound, 1.0 + self.bound)

    def reaches_nonpositive(self) -> bool:
        """Whether the law's support reaches ``value / nominal <= 0`` (bounded laws of 100 % or more)."""
        return False

    def fill_factors(self, rng: np.random.Generator, out: np.ndarray) -> None:
        """``out[:] = 1 + sample(rng, out.size)``, in place where the law allows it (the sampler's path)."""
        out[:] = self.sample(rng, out.size)
        out += 1.0


#: widest tolerance a law accepts (1000 %): wider ones only overflow the variance sums
MAX_TOLERANCE = 10.0
#: range of the number of standard deviations a tolerance may span
SIGMAS_RANGE = (0.5, 20.0)


def _check_sigmas(sigmas: float) -> float:
    if not (sigmas > 0 and math.isfinite(sigmas)):
        raise ToleranceError(f"sigmas must be a positive number (got {sigmas!r})")
    low, high = SIGMAS_RANGE
    if not low <= sigmas <= high:
        raise ToleranceError(f"sigmas must lie in [{low:g}, {high:g}] (got {sigmas:g}): a tolerance spans a "
                             "few standard deviations")
    return float(sigmas)


def _check_tolerance(tolerance: float) -> float:
    tolerance = float(tolerance)
    if not math.isfinite(tolerance) or tolerance < 0:
        raise ToleranceError(f"tolerance must be a finite number >= 0 (got {tolerance!r})")
    if tolerance > MAX_TOLERANCE:
        raise ToleranceError(f"tolerance {_percent(tolerance)} is wider than the {_percent(MAX_TOLERANCE)} "
                             "accepted")
    return tolerance


def _percent(value: float) -> str:
    return f"{value * 100:g}%"


@dataclass(frozen=True)
class Uniform(Distribution):
    """Uniform deviation in ``[-tolerance, +tolerance]``."""

    tolerance: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "tolerance", _check_tolerance(self.tolerance))

    @property
    def bound(self) -> float:
        return self.tolerance

    @property
    def std(self) -> float:
        return self.tolerance / math.sqrt(3.0)

    def sample(self, rng: np.random.Generator, size: int) -> np.ndarray:
        return rng.uniform(-self.tolerance, self.tolerance, size)

    def fill_factors(self, rng: np.random.Generator, out: np.ndarray) -> None:
        rng.random(out=out)
        out *= 2 * self.tolerance
        out += 1.0 - self.tolerance

    def describe(self) -> str:
        return f"uniform ±{_percent(self.tolerance)}"

    def reaches_nonpositive(self) -> bool:
        return self.tolerance >= 1.0


@dataclass(frozen=True)
class Gaussian(Distribution):
    """Normal deviation with ``sigma = tolerance / sigmas`` (tolerance = ``sigmas`` standard deviations)."""

    tolerance: float
    sigmas: float = 3.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "tolerance", _check_tolerance(self.tolerance))
        object.__setattr__(self, "sigmas", _check_sigmas(self.sigmas))

    @property
    def sigma(self) -> float:
        """Standard deviation of the deviation."""
        return self.tolerance / self.sigmas

    @property
    def bound(self) -> float:
        return self.tolerance

    @property
    def std(self) -> float:
        return self.sigma

    def sample(self, rng: np.random.Generator, size: int) -> np.ndarray:
        deviation = rng.standard_normal(size)
        deviation *= self.sigma
        return deviation

    def fill_factors(self, rng: np.random.Generator, out: np.ndarray) -> None:
        rng.standard_normal(out=out)
        out *= self.sigma
        out += 1.0

    def describe(self) -> str:
        return f"gauss ±{_percent(self.tolerance)} ({self.sigmas:g} sigma)"


@dataclass(frozen=True)
class TruncatedGaussian(Distribution):
    """Normal deviation (``sigma = tolerance / sigmas``) restricted to ``[-tolerance, +tolerance]``.

    This is what binned parts look like: the distribution of the process,
    with everything outside the tolerance band sorted out.  Sampling is by
    inverse CDF, so it takes exactly ``size`` uniform draws.
    """

    tolerance: float
    sigmas: float = 3.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "tolerance", _check_tolerance(self.tolerance))
        object.__setattr__(self, "sigmas", _check_sigmas(self.sigmas))

    @property
    def sigma(self) -> float:
        """Standard deviation of the underlying (untruncated) normal."""
        return self.tolerance / self.sigmas

    @property
    def bound(self) -> float:
        return self.tolerance

    @property
    def std(self) -> float:
        k = self.sigmas
        density = math.exp(-0.5 * k * k) / math.sqrt(2 * math.pi)
        mass = math.erf(k / math.sqrt(2))
        return self.sigma * math.sqrt(max(0.0, 1 - 2 * k * density / mass))

    def sample(self, rng: np.random.Generator, size: int) -> np.ndarray:
        from scipy.special import ndtr, ndtri

        edge = float(ndtr(-self.sigmas))
        uniform = rng.uniform(edge, 1.0 - edge, size)
        return ndtri(uniform) * self.sigma

    def describe(self) -> str:
        return f"truncated gauss ±{_percent(self.tolerance)} ({self.sigmas:g} sigma)"

    def reaches_nonpositive(self) -> bool:
        return self.tolerance >= 1.0


@dataclass(frozen=True)
class LogNormal(Distribution):
    """Lognormal factor: ``ln(value / nominal)`` is normal with ``sigma = ln(1 + tolerance) / sigmas``.

    The factor lies within ``[1/(1+t), 1+t]`` at ``sigmas`` standard
    deviations (``t = tolerance``) and is always positive, so any width stays
    physical (a 300 % lognormal capacitor spans a quarter to four times its
    nominal at 3 sigma).  For small tolerances it equals the Gaussian to
    first order.

    Examples
    --------
    >>> import numpy as np
    >>> law = LogNormal(3.0)
    >>> law.factor_range
    (0.25, 4.0)
    >>> bool(np.all(law.sample(np.random.default_rng(0), 100000) > -1))
    True
    """

    tolerance: float
    sigmas: float = 3.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "tolerance", _check_tolerance(self.tolerance))
        object.__setattr__(self, "sigmas", _check_sigmas(self.sigmas))

    @property
    def sigma(self) -> float:
        """Standard deviation of ``ln(value / nominal)``."""
        return math.log1p(self.tolerance) / self.sigmas

    @property
    def bound(self) -> float:
        return self.tolerance

    @property
    def factor_range(self) -> tuple[float, float]:
        return (1.0 / (1.0 + self.tolerance), 1.0 + self.tolerance)

    @property
    def std(self) -> float:
        variance = self.sigma ** 2
        return math.sqrt(math.expm1(variance) * math.exp(variance))

    def sample(self, rng: np.random.Generator, size: int) -> np.ndarray:
        deviation = rng.standard_normal(size)
        deviation *= self.sigma
        return np.expm1(deviation)

    def fill_factors(self, rng: np.random.Generator, out: np.ndarray) -> None:
        rng.standard_normal(out=out)
        out *= self.sigma
        np.exp(out, out=out)

    def describe(self) -> str:
        return f"lognormal ×/÷{1 + self.tolerance:g} ({self.sigmas:g} sigma)"


@dataclass(frozen=True)
class Custom(Distribution):
    """A user-supplied sampler ``sampler(rng, size) -> array``.

    Parameters
    ----------
    sampler
        Called with a :class:`numpy.random.Generator` and a sample count; must
        return ``size`` numbers and draw only from that generator (that keeps
        results reproducible and independent of chunking).  For process pools
        it must be picklable (a module-level function).
    kind
        ``"relative"``: the sampler returns deviations ``d`` (value =
        ``nominal * (1 + d)``); ``"value"``: it returns part values.
    bound_value
        Worst-case half-range of the relative deviation (for corners and EVA),
        read back as :attr:`bound`; default: estimated as the largest absolute
        deviation of 4096 draws from a fixed seed.
    std_value
        Standard deviation of the relative deviation, read back as
        :attr:`std`; default estimated the same way.

    Examples
    --------
    >>> import numpy as np
    >>> def two_bins(rng, size):   # module level, so process pools can pickle it
    ...     return rng.choice([-0.01, 0.01], size)
    >>> sampler = Custom(two_bins, bound_value=0.01)
    >>> sampler.bound, sorted(set(sampler.sample(np.random.default_rng(0), 8).tolist()))
    (0.01, [-0.01, 0.01])
    """

    sampler: Callable[[np.random.Generator, int], Any]
    kind: str = "relative"
    bound_value: float | None = None
    std_value: float | None = None
    nominal: float | None = None  # set when kind == "value" is resolved against a part

    def __post_init__(self) -> None:
        if not callable(self.sampler):
            raise ToleranceError("a custom sampler must be callable as sampler(rng, size)")
        if self.kind not in ("relative", "value"):
            raise ToleranceError(f"custom sampler kind must be 'relative' or 'value' (got {self.kind!r})")

    def _estimate(self) -> np.ndarray:
        if self.kind == "value" and self.nominal is None:
            raise ToleranceError("a value sampler needs its part's nominal value to estimate bounds")
        return self.sample(np.random.default_rng(20240611), 4096)

    @property
    def bound(self) -> float:
        if self.bound_value is not None:
            return float(self.bound_value)
        return float(np.max(np.abs(self._estimate())))

    @property
    def std(self) -> float:
        if self.std_value is not None:
            return float(self.std_value)
        return float(np.std(self._estimate()))

    def sample(self, rng: np.random.Generator, size: int) -> np.ndarray:
        drawn = np.asarray(self.sampler(rng, size), dtype=float)
        if drawn.shape != (size,):
            drawn = np.broadcast_to(drawn, (size,)) if drawn.ndim == 0 else drawn.reshape(-1)
        if drawn.shape != (size,):
            raise ToleranceError(f"custom sampler returned {drawn.size} values instead of {size}")
        if self.kind == "value":
            if self.nominal is None:
                raise ToleranceError("a value sampler must be resolved against a part first")
            return drawn / self.nominal - 1.0
        return drawn

    def describe(self) -> str:
        name = getattr(self.sampler, "__name__", "sampler")
        return f"custom {name} ({self.kind})"


#: accepted distribution names (CLI ``--dist`` and design.toml ``distribution``)
DISTRIBUTION_NAMES: dict[str, str] = {
    "gauss": "gauss", "gaussian": "gauss", "normal": "gauss",
    "uniform": "uniform", "flat": "uniform",
    "truncated_gauss": "truncated_gauss", "truncated-gauss": "truncated_gauss",
    "truncated_gaussian": "truncated_gauss", "truncgauss": "truncated_gauss", "truncnorm": "truncated_gauss",
    "lognormal": "lognormal", "log-normal": "lognormal", "lognorm": "lognormal",
}


def make_distribution(name: str, tolerance: float | str, *, sigmas: float = 3.0) -> Distribution:
    """A distribution by name (``gauss``, ``uniform``, ``truncated_gauss``, ``lognormal``) and tolerance.

    Parameters
    ----------
    name
        Distribution name or alias (case-insensitive), see :data:`DISTRIBUTION_NAMES`.
    tolerance
        Half-width as a fraction or text (:func:`parse_tolerance`).
    sigmas
        The tolerance spans this many standard deviations (Gaussian kinds, lognormal).

    Examples
    --------
    >>> make_distribution("uniform", "5%"), make_distribution("gauss", 0.01)
    (Uniform(tolerance=0.05), Gaussian(tolerance=0.01, sigmas=3.0))
    """
    key = DISTRIBUTION_NAMES.get(str(name).strip().lower())
    if key is None:
        known = ", ".join(sorted(set(DISTRIBUTION_NAMES.values())))
        raise ToleranceError(f"unknown distribution {name!r} (use one of: {known})")
    value = parse_tolerance(tolerance)
    if key == "uniform":
        return Uniform(value)
    if key == "gauss":
        return Gaussian(value, sigmas)
    if key == "lognormal":
        return LogNormal(value, sigmas)
    return TruncatedGaussian(value, sigmas)
