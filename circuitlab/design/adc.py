"""``[adc]`` of design.toml: the converter that samples the design's sampled node.

The noise section and the ``adc-noise`` check compare the analog noise integrated over the
band of interest with the converter's step and its quantization noise::

    [adc]
    bits = 12              # resolution
    full_scale_v = 3.3     # input span (V): the reference of a unipolar converter

    LSB = full_scale_v / 2**bits          quantization noise = LSB / sqrt(12) rms

The node it samples is ``[io] sampled`` (default the envelope, else the output), and its
sampling rate is ``[spec] sampling_rate_hz``, the one the anti-alias and Nyquist checks read:
``[adc]`` has no second rate key.
"""

from __future__ import annotations

import math
from typing import Any

from circuitlab.data_classes import dataclass

__all__ = ["Adc", "adc_section", "ADC_KEYS", "MAX_BITS"]

ADC_KEYS = ("bits", "full_scale_v")
#: the widest converter accepted (a 32-bit sigma-delta is the widest sold)
MAX_BITS = 32
#: the widest input span accepted (V)
MAX_FULL_SCALE_V = 1e4


@dataclass(frozen=True)
class Adc:
    """An analog-to-digital converter: resolution and input span.

    Attributes
    ----------
    bits
        Resolution (1 .. 32).
    full_scale_v
        Input span in V (``LSB = full_scale_v / 2**bits``).

    Examples
    --------
    >>> adc = Adc(bits=12, full_scale_v=3.3)
    >>> round(adc.lsb_v * 1e6, 2), round(adc.quantization_rms_v * 1e6, 2)
    (805.66, 232.58)
    """

    bits: int
    full_scale_v: float

    @property
    def lsb_v(self) -> float:
        """The step, ``full_scale_v / 2**bits`` (V)."""
        return self.full_scale_v / 2**self.bits

    @property
    def quantization_rms_v(self) -> float:
        """The quantization noise of a uniform rounding error, ``LSB / sqrt(12)`` (V rms)."""
        return self.lsb_v / math.sqrt(12)

    def describe(self) -> str:
        """``12-bit, 3.3 V full scale`` (report and messages)."""
        return f"{self.bits}-bit, {self.full_scale_v:g} V full scale"


def adc_section(ctx: Any, data: Any) -> Adc | None:
    """Validate ``[adc]`` (``ctx`` is the schema's reading context: located errors).

    Parameters
    ----------
    ctx
        :class:`circuitlab.design.schema` context.
    data
        The table, or ``None``.

    Returns
    -------
    Adc or None

    Raises
    ------
    circuitlab.errors.DesignError
        One line naming design.toml, the line and the key.
    """
    from circuitlab.values import try_parse_value

    if data is None:
        return None
    if not isinstance(data, dict):
        raise ctx.error("[adc]", "expected a table")
    for key in data:
        if key in ("sample_rate_hz", "sampling_rate_hz", "fs_hz"):
            raise ctx.error(f"[adc].{key}", "the sampling rate is [spec] sampling_rate_hz (the anti-alias "
                            "and Nyquist checks read it there)", table="adc", key=key)
        if key not in ADC_KEYS:
            raise ctx.error(f"[adc].{key}", f"unknown key (allowed: {', '.join(ADC_KEYS)})", table="adc", key=key)
    for key in ADC_KEYS:
        if key not in data:
            raise ctx.error(f"[adc].{key}", "missing required key", table="adc")
    bits = data["bits"]
    if isinstance(bits, bool) or not isinstance(bits, int) or not 1 <= bits <= MAX_BITS:
        raise ctx.error("[adc].bits", f"expected a whole number of bits 1 .. {MAX_BITS}, got {bits!r}",
                        table="adc", key="bits")
    span = data["full_scale_v"]
    value = (try_parse_value(span) if isinstance(span, str)
             else None if isinstance(span, bool) or not isinstance(span, (int, float)) else float(span))
    if value is None or not math.isfinite(value) or not 0 < value <= MAX_FULL_SCALE_V:
        raise ctx.error("[adc].full_scale_v", f"expected a voltage > 0 and <= {MAX_FULL_SCALE_V:g} V, "
                        f"got {span!r}", table="adc", key="full_scale_v")
    return Adc(bits=bits, full_scale_v=float(value))
