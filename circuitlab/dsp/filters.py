"""Validated IIR filter design as second-order sections (SOS) for the filter network of thesis §4.2.1.

A Butterworth band-pass with gain ``G_b`` and elliptic band-stops of unit gain, each designed as
SOS (never ``(b, a)``: eighth-order polynomials lose precision) with ``fs`` in Hz, after checking
every band edge lies strictly between 0 and Nyquist.  What "4th-order" and the band edges mean
here: docs/dsp_design.md, "circuitlab.dsp.filters".

Examples
--------
>>> from circuitlab.dsp.filters import BandPass, BandStop, design_network
>>> sos = design_network(BandPass(10.0, 50.0, gain=100.0),
...                      (BandStop(1.0, 11.0), BandStop(45.0, 186.2)), fs=380.0)
>>> sos.shape
(12, 6)
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from circuitlab.data_classes import dataclass
from circuitlab.errors import SpecificationError, warn_numerical

__all__ = [
    "NYQUIST_MARGIN",
    "BandPass",
    "BandStop",
    "check_band",
    "butterworth_bandpass_sos",
    "elliptic_bandstop_sos",
    "cascade_sos",
    "design_network",
]

#: Fraction of the Nyquist frequency suggested (and used when clipping) for an
#: upper edge that was specified at or above Nyquist.
NYQUIST_MARGIN = 0.98


def _positive_int(value: object, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or int(value) < 1:
        raise SpecificationError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def _finite(value: object, name: str) -> float:
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise SpecificationError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(number):
        raise SpecificationError(f"{name} must be finite, got {value!r}")
    return number


@dataclass(frozen=True)
class BandPass:
    """Butterworth band-pass specification.

    Parameters
    ----------
    low_hz, high_hz
        -3 dB edges in Hz.
    order
        Prototype order ``N`` (``2N`` poles); the thesis uses 4.
    gain
        Pass-band gain ``G_b`` multiplied into the first section (thesis: 100).
    """

    low_hz: float
    high_hz: float
    order: int = 4
    gain: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "low_hz", _finite(self.low_hz, "band_pass.low_hz"))
        object.__setattr__(self, "high_hz", _finite(self.high_hz, "band_pass.high_hz"))
        object.__setattr__(self, "order", _positive_int(self.order, "band_pass.order"))
        gain = _finite(self.gain, "band_pass.gain")
        if gain == 0.0:
            raise SpecificationError("band_pass.gain must be non-zero, got 0")
        object.__setattr__(self, "gain", gain)


@dataclass(frozen=True)
class BandStop:
    """Elliptic band-stop specification.

    Parameters
    ----------
    low_hz, high_hz
        Pass-band edges in Hz (the response is attenuated between them).
    order
        Prototype order ``N`` (``2N`` poles); the thesis uses 4.
    passband_ripple_db
        Peak-to-peak pass-band ripple in dB (thesis: 0.01 dB).
    stopband_attenuation_db
        Minimum stop-band attenuation in dB (thesis: 40 dB).
    """

    low_hz: float
    high_hz: float
    order: int = 4
    passband_ripple_db: float = 0.01
    stopband_attenuation_db: float = 40.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "low_hz", _finite(self.low_hz, "band_stop.low_hz"))
        object.__setattr__(self, "high_hz", _finite(self.high_hz, "band_stop.high_hz"))
        object.__setattr__(self, "order", _positive_int(self.order, "band_stop.order"))
        ripple = _finite(self.passband_ripple_db, "band_stop.passband_ripple_db")
        attenuation = _finite(self.stopband_attenuation_db, "band_stop.stopband_attenuation_db")
        if ripple <= 0.0:
            raise SpecificationError(f"band_stop.passband_ripple_db must be > 0 dB, got {ripple:g}")
        if attenuation <= ripple:
            raise SpecificationError(
                f"band_stop.stopband_attenuation_db = {attenuation:g} dB must exceed the "
                f"pass-band ripple {ripple:g} dB"
            )
        object.__setattr__(self, "passband_ripple_db", ripple)
        object.__setattr__(self, "stopband_attenuation_db", attenuation)


def check_band(
    low_hz: float,
    high_hz: float,
    *,
    fs: float,
    name: str = "band",
    clip_to_nyquist: bool = False,
) -> tuple[float, float]:
    """Check (and optionally clip) a pair of band edges against ``fs``.

    Parameters
    ----------
    low_hz, high_hz
        Band edges in Hz.
    fs
        Sampling rate in Hz.
    name
        Name of the band used in messages (``"band_stops[1]"``).
    clip_to_nyquist
        If true, an upper edge at or above Nyquist is replaced by
        ``NYQUIST_MARGIN * fs / 2`` and a :class:`~circuitlab.errors.NumericalWarning`
        is emitted; otherwise it is refused.

    Returns
    -------
    tuple of float
        The (possibly clipped) edges.

    Raises
    ------
    circuitlab.errors.SpecificationError
        If ``fs <= 0``, an edge is <= 0 or >= Nyquist (unless clipped), or
        ``low_hz >= high_hz``.  The one-line message names the parameter, its
        value, the Nyquist frequency and a suggested value.
    """
    fs = _finite(fs, "fs")
    if fs <= 0.0:
        raise SpecificationError(f"fs = {fs:g} Hz must be positive")
    low_hz = _finite(low_hz, f"{name}.low_hz")
    high_hz = _finite(high_hz, f"{name}.high_hz")
    nyquist = fs / 2.0
    suggested = NYQUIST_MARGIN * nyquist
    where = f"(Nyquist {nyquist:g} Hz at fs = {fs:g} Hz)"
    for edge_name, edge in (("low_hz", low_hz), ("high_hz", high_hz)):
        if edge <= 0.0:
            raise SpecificationError(
                f"{name}.{edge_name} = {edge:g} Hz must be above 0 Hz {where}; "
                f"suggested value: {min(1.0, 0.01 * nyquist):g} Hz"
            )
    if low_hz >= nyquist:
        raise SpecificationError(
            f"{name}.low_hz = {low_hz:g} Hz is at or above Nyquist {where}; "
            f"suggested value: below {suggested:g} Hz"
        )
    if high_hz >= nyquist:
        if not clip_to_nyquist:
            raise SpecificationError(
                f"{name}.high_hz = {high_hz:g} Hz is at or above Nyquist {where}; "
                f"suggested value: {suggested:.6g} Hz ({NYQUIST_MARGIN:g}*Nyquist), "
                "or ask to clip it (clip_to_nyquist=True, CLI --clip-to-nyquist)"
            )
        warn_numerical(
            f"{name}.high_hz = {high_hz:g} Hz clipped to {suggested:.6g} Hz "
            f"({NYQUIST_MARGIN:g}*Nyquist) because it is at or above Nyquist {where}",
            stacklevel=2,
        )
        high_hz = suggested
    if low_hz >= high_hz:
        raise SpecificationError(
            f"{name}.low_hz = {low_hz:g} Hz must be below {name}.high_hz = {high_hz:g} Hz {where}; "
            f"suggested value: swap the edges ({name} = {min(low_hz, high_hz):g}:"
            f"{max(low_hz, high_hz):g} Hz)"
        )
    return low_hz, high_hz


def _check_stable(sos: np.ndarray, name: str) -> None:
    from scipy.signal import sos2zpk

    _, poles, _ = sos2zpk(sos)
    radius = float(np.max(np.abs(poles))) if poles.size else 0.0
    if not radius < 1.0:
        raise SpecificationError(
            f"{name}: the designed filter is unstable (pole radius {radius:.12g}); "
            "widen the band or raise its edges"
        )
    if radius > 1.0 - 1e-7:
        warn_numerical(
            f"{name}: pole radius {radius:.12g} is within 1e-7 of the unit circle because the band "
            "is very narrow compared with fs; the response is sensitive to rounding",
            stacklevel=3,
        )


def butterworth_bandpass_sos(
    low_hz: float,
    high_hz: float,
    *,
    fs: float,
    order: int = 4,
    gain: float = 1.0,
    clip_to_nyquist: bool = False,
    name: str = "band_pass",
) -> np.ndarray:
    """Design a Butterworth band-pass as SOS, rows ``[b0, b1, b2, 1, a1, a2]``, with a pass-band gain.

    Parameters
    ----------
    low_hz, high_hz
        -3 dB edges in Hz.
    fs
        Sampling rate in Hz.
    order
        Prototype order ``N`` (``N`` sections, ``2N`` poles).
    gain
        Pass-band gain multiplied into the numerator of the first section.
    clip_to_nyquist
        Clip an upper edge at or above Nyquist to 0.98*Nyquist (with a warning) instead of refusing it.
    name
        Name used in error messages.

    Raises
    ------
    circuitlab.errors.SpecificationError
        For an impossible specification (see :func:`check_band`).

    Examples
    --------
    The band-pass of thesis §4.2.1 (10-50 Hz, N = 4, G_b = 100 at 380 Hz) is 3 dB down at its edges:

    >>> from scipy.signal import sosfreqz
    >>> sos = butterworth_bandpass_sos(10, 50, fs=380, gain=100)
    >>> sos.shape, np.round(np.abs(sosfreqz(sos, [10, 50], fs=380)[1]), 2)
    ((4, 6), array([70.71, 70.71]))
    """
    from scipy.signal import butter

    order = _positive_int(order, f"{name}.order")
    gain = _finite(gain, f"{name}.gain")
    low_hz, high_hz = check_band(low_hz, high_hz, fs=fs, name=name, clip_to_nyquist=clip_to_nyquist)
    sos = np.array(butter(order, [low_hz, high_hz], btype="bandpass", output="sos", fs=fs), dtype=float)
    sos[0, :3] *= gain
    _check_stable(sos, name)
    return sos


def elliptic_bandstop_sos(
    low_hz: float,
    high_hz: float,
    *,
    fs: float,
    order: int = 4,
    passband_ripple_db: float = 0.01,
    stopband_attenuation_db: float = 40.0,
    clip_to_nyquist: bool = False,
    name: str = "band_stop",
) -> np.ndarray:
    """Design an elliptic band-stop of unit gain as SOS (``order`` sections).

    Parameters
    ----------
    low_hz, high_hz
        Pass-band edges in Hz; the response is attenuated between them.
    fs
        Sampling rate in Hz.
    order
        Prototype order ``N``.
    passband_ripple_db
        Peak-to-peak pass-band ripple in dB.
    stopband_attenuation_db
        Minimum stop-band attenuation in dB.
    clip_to_nyquist
        Clip an upper edge at or above Nyquist to 0.98*Nyquist (with a warning).
    name
        Name used in error messages.

    Raises
    ------
    circuitlab.errors.SpecificationError
        For an impossible specification (see :func:`check_band`).

    Examples
    --------
    The thesis' "low filter" (1-11 Hz, 0.01 dB ripple, 40 dB): at least 35 dB down inside, within
    the ripple outside:

    >>> from scipy.signal import sosfreqz
    >>> response = sosfreqz(elliptic_bandstop_sos(1, 11, fs=380), [6.0, 100.0], fs=380)[1]
    >>> bool(20 * np.log10(abs(response[0])) < -35), bool(abs(20 * np.log10(abs(response[1]))) <= 0.01)
    (True, True)
    """
    from scipy.signal import ellip

    order = _positive_int(order, f"{name}.order")
    low_hz, high_hz = check_band(low_hz, high_hz, fs=fs, name=name, clip_to_nyquist=clip_to_nyquist)
    sos = np.array(
        ellip(
            order,
            float(passband_ripple_db),
            float(stopband_attenuation_db),
            [low_hz, high_hz],
            btype="bandstop",
            output="sos",
            fs=fs,
        ),
        dtype=float,
    )
    _check_stable(sos, name)
    return sos


def cascade_sos(*sections: np.ndarray) -> np.ndarray:
    """Cascade SOS arrays into one network (the product of their responses).

    Parameters
    ----------
    *sections
        SOS arrays of shape ``(n_i, 6)``.

    Examples
    --------
    An empty cascade is the identity section:

    >>> cascade_sos()
    array([[1., 0., 0., 1., 0., 0.]])
    """
    blocks = [np.atleast_2d(np.asarray(s, dtype=float)) for s in sections if np.size(s)]
    for block in blocks:
        if block.ndim != 2 or block.shape[1] != 6:
            raise SpecificationError(f"SOS arrays must have shape (n, 6), got {block.shape}")
    if not blocks:
        return np.array([[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]])
    return np.vstack(blocks)


def design_network(
    band_pass: BandPass | None,
    band_stops: Sequence[BandStop] = (),
    *,
    fs: float,
    clip_to_nyquist: bool = False,
    order_convention: str = "prototype",
) -> np.ndarray:
    """Design the thesis filter network: band-pass then band-stops, as one SOS.

    Parameters
    ----------
    band_pass
        Butterworth band-pass specification, or None for no band-pass.
    band_stops
        Elliptic band-stop specifications, cascaded in order.
    fs
        Sampling rate in Hz.
    clip_to_nyquist
        Clip upper edges at or above Nyquist to 0.98*Nyquist with a warning.
    order_convention
        ``"prototype"`` (each ``order`` is the prototype order N: 2N poles) or
        ``"polynomial"`` (each ``order`` is the number of poles, the degree of
        eq. 4.1's polynomials; it must be even).

    Returns
    -------
    numpy.ndarray
        SOS array of shape ``(n_sections, 6)``.

    Raises
    ------
    circuitlab.errors.SpecificationError
        If any band is impossible at ``fs``; the message names the band
        (``band_pass``, ``band_stops[i]``).

    Examples
    --------
    >>> design_network(BandPass(10.0, 50.0), fs=380.0, order_convention="polynomial").shape
    (2, 6)
    """
    if order_convention not in ("prototype", "polynomial"):
        raise SpecificationError(
            f"order_convention must be 'prototype' or 'polynomial', got {order_convention!r}"
        )

    def prototype(order: int, name: str) -> int:
        if order_convention == "prototype":
            return order
        if order % 2:
            raise SpecificationError(
                f"{name}.order = {order}: a band filter has an even number of poles "
                "(order_convention='polynomial')"
            )
        return order // 2

    parts: list[np.ndarray] = []
    if band_pass is not None:
        parts.append(
            butterworth_bandpass_sos(
                band_pass.low_hz,
                band_pass.high_hz,
                fs=fs,
                order=prototype(band_pass.order, "band_pass"),
                gain=band_pass.gain,
                clip_to_nyquist=clip_to_nyquist,
                name="band_pass",
            )
        )
    for index, stop in enumerate(band_stops):
        parts.append(
            elliptic_bandstop_sos(
                stop.low_hz,
                stop.high_hz,
                fs=fs,
                order=prototype(stop.order, f"band_stops[{index}]"),
                passband_ripple_db=stop.passband_ripple_db,
                stopband_attenuation_db=stop.stopband_attenuation_db,
                clip_to_nyquist=clip_to_nyquist,
                name=f"band_stops[{index}]",
            )
        )
    return cascade_sos(*parts)
