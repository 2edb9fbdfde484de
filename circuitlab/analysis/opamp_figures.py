"""The op-amp figures of a macromodel subcircuit, measured by simulating small test benches.

:func:`measure_opamp` places a five-pin op-amp subcircuit (pins ``inp inn vcc vee out``, the
order of the vendor macromodels, e.g. ``circuitlab/models/macromodels/*.lib``) in four
benches at given supply rails and reads: the open-loop DC gain and unity-gain frequency
(open-loop AC, loop closed at DC through an inductor), the slew rate (a large step into a
unity-gain follower), the output swing to each rail (overdriven output into a load to
mid-supply) and the input common-mode range (an inverting bench that holds the output at
mid-supply while the inputs follow the common-mode voltage).  The same benches run on
either engine (``"builtin"`` or ``"ngspice"``), so the figures of both can be compared.
Results are cached (in this process) per model file contents, subcircuit, rails, load and engine.
A bench that does not behave as an op-amp's (no gain, no crossover, no step response) raises
:class:`~circuitlab.errors.AnalysisError`.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from circuitlab.analysis.ac import ac_analysis
from circuitlab.analysis.op import operating_point
from circuitlab.analysis.tran import transient
from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError, warn_numerical
from circuitlab.netlist.circuit import Circuit

__all__ = ["OpAmpFigures", "measure_opamp", "CM_THRESHOLD_V", "OVERDRIVE_V"]

#: Input-referred offset shift (V) that marks the edge of the common-mode range.
CM_THRESHOLD_V = 10e-3
#: Differential overdrive (V) of the output-swing bench.
OVERDRIVE_V = 0.1
#: Frequency (Hz) at which the open-loop gain is read as the DC gain A0.
DC_GAIN_FREQUENCY_HZ = 1e-3
#: Inductor and capacitor that close the open-loop bench's loop at DC only; the inductor's
#: 6 GOhm at the A0 frequency leaves the output unloaded, the capacitor grounds V(inn) in AC
_LOOP_L_H = 1e12
_LOOP_C_F = 1.0
#: Truncation-error factor of the builtin engine's slew transient (see :func:`_slew`).
_SLEW_TRTOL = 50.0
_TIGHT = ".options reltol=1e-9 vntol=1e-12 abstol=1e-15"
#: Newton tolerances of the builtin engine's operating points.
_OP_OPTIONS = {"reltol": 1e-9, "vntol": 1e-12, "abstol": 1e-15}


def _operating_point(circuit: Circuit, engine: str):
    return operating_point(circuit, engine=engine, **(_OP_OPTIONS if engine == "builtin" else {}))


@dataclass(frozen=True)
class OpAmpFigures:
    """Figures measured from one op-amp subcircuit at one pair of rails.

    Attributes
    ----------
    model
        ``FILE:SUBCKT`` of the measured subcircuit.
    rails
        ``(vee, vcc)`` in volts.
    load_ohm
        Load of the swing bench (to mid-supply).
    a0
        Open-loop DC gain (V/V).
    gbw_hz
        Unity-gain frequency of the open-loop response.
    slew_rise, slew_fall
        Slew rates (V/s) of a follower's rising and falling large step.
    swing
        ``(low, high)`` output voltage of the overdriven output into ``load_ohm``.
    common_mode
        ``(low, high)`` input common-mode range: where the input offset moves by
        :data:`CM_THRESHOLD_V` from its mid-supply value (a rail where it never does).
    engine
        The engine that ran the benches.
    """

    model: str
    rails: tuple[float, float]
    load_ohm: float
    a0: float
    gbw_hz: float
    slew_rise: float
    slew_fall: float
    swing: tuple[float, float]
    common_mode: tuple[float, float]
    engine: str

    @property
    def slew(self) -> float:
        """The slower of the two slew rates (V/s)."""
        return min(self.slew_rise, self.slew_fall)


def _bench(include: Path, subcircuit: str, rails: tuple[float, float], body: str, *, tight: bool = True) -> Circuit:
    vee, vcc = rails
    # tight Newton tolerances for ngspice's operating points (its default reltol 1e-3 leaves
    # mV in an output the common-mode bench reads to uV); the builtin takes _OP_OPTIONS
    text = (f"op-amp bench {subcircuit}\n.include \"{include}\"\n" + (_TIGHT + "\n" if tight else "")
            + f"VCC vcc 0 dc {vcc!r}\nVEE vee 0 dc {vee!r}\nVMID mid 0 dc {(vcc + vee) / 2!r}\n"
            f"XDUT inp inn vcc vee out {subcircuit}\n{body}.end\n")
    return Circuit.from_spice(text)


def _ac_at(circuit: Circuit, node: str, reference: str | None, frequency: float, engine: str) -> complex:
    if engine == "builtin":
        return complex(ac_analysis(circuit, node=node, reference=reference,
                                   frequencies=np.array([frequency])).response[0])
    # ngspice sweeps a grid only: the two ends of a one-step sweep, the first at `frequency`
    result = ac_analysis(circuit, node=node, reference=reference, fstart=frequency,
                         fstop=frequency * (1 + 1e-9), points_per_decade=1, engine=engine)
    return complex(result.response[0])


def _open_loop(include: Path, subcircuit: str, rails: tuple[float, float], engine: str) -> tuple[float, float]:
    """A0 and the unity-gain frequency of ``V(out) / (V(inp) - V(inn))``."""
    from scipy.optimize import brentq

    bench = _bench(include, subcircuit, rails,
                   f"VIN inp mid dc 0 ac 1\nLFB out inn {_LOOP_L_H!r}\nCFB inn 0 {_LOOP_C_F!r}\n")

    def gain(frequency: float) -> float:
        out = _ac_at(bench, "out", None, frequency, engine)
        differential = _ac_at(bench, "inp", "inn", frequency, engine)
        return abs(out / differential)

    a0 = gain(DC_GAIN_FREQUENCY_HZ)
    if not a0 > 1:
        raise AnalysisError(f"{subcircuit}: open-loop gain {a0:g} at {DC_GAIN_FREQUENCY_HZ:g} Hz is not above 1 "
                            f"at rails {rails} (pins must be inp inn vcc vee out)")
    lower = gain(DC_GAIN_FREQUENCY_HZ / 10)
    if abs(lower - a0) > 1e-4 * lower:
        warn_numerical(f"{subcircuit}: the open-loop gain still changes below {DC_GAIN_FREQUENCY_HZ:g} Hz "
                       f"({lower:.6g} at a tenth of it, {a0:.6g} there): its dominant pole is so low that "
                       "A0 is read on the roll-off")
    low = DC_GAIN_FREQUENCY_HZ
    high = low * 10
    while gain(high) > 1:
        low, high = high, high * 10
        if high > 1e12:
            raise AnalysisError(f"{subcircuit}: no unity-gain crossover below 1 THz")
    log_f = brentq(lambda x: math.log(gain(10.0 ** x)), math.log10(low), math.log10(high), xtol=1e-10)
    return a0, 10.0 ** log_f


def _slew(include: Path, subcircuit: str, rails: tuple[float, float], gbw_hz: float,
          engine: str) -> tuple[float, float]:
    """Rising and falling slew rate of a follower's step of 30 % of the supply span about mid-supply."""
    vee, vcc = rails
    mid, half = (vcc + vee) / 2, 0.15 * (vcc - vee)
    low, high = mid - half, mid + half
    duration = 200.0 / gbw_hz
    for _ in range(8):
        delay, width, edge = duration / 20, duration / 2, duration * 1e-4
        bench = _bench(include, subcircuit, rails,
                       f"VIN inp 0 dc {low!r} PULSE({low!r} {high!r} {delay!r} {edge!r} {edge!r} "
                       f"{width!r} {4 * duration!r})\nRFB out inn 1\n", tight=False)
        # the builtin kernel bounds the truncation error of each node voltage, and at the Miller
        # integrator's virtual-ground node (a few 100 uV, tolerance ~1e-5 V) it rejects every
        # step once the follower slews; ngspice bounds each capacitor's charge (C2's volts) and
        # runs at its default trtol; a looser trtol runs here
        options = {"trtol": _SLEW_TRTOL} if engine == "builtin" else {}
        result = transient(bench, stop=duration, step=duration / 4000, nodes=["out"], engine=engine, **options)
        time, out = np.asarray(result.time), np.asarray(result.voltage("out"))
        rise = (time > delay) & (time <= delay + width)
        fall = time > delay + width
        try:
            return (_edge_rate(time[rise], out[rise], low, high), _edge_rate(time[fall], out[fall], high, low))
        except ValueError:
            duration *= 4  # the step did not reach 80 % within its half period: slower part
    raise AnalysisError(f"{subcircuit}: the follower's output does not follow a {2 * half:g} V step")


def _edge_rate(time: np.ndarray, out: np.ndarray, start: float, end: float) -> float:
    """Slope of the 20 % .. 80 % part of one edge from ``start`` to ``end`` (linear crossings)."""
    step = end - start
    progress = (out - start) / step
    times = []
    for level in (0.2, 0.8):
        above = np.nonzero(progress >= level)[0]
        if above.size == 0 or above[0] == 0:
            raise ValueError("edge incomplete")
        k = above[0]
        fraction = (level - progress[k - 1]) / (progress[k] - progress[k - 1])
        times.append(time[k - 1] + fraction * (time[k] - time[k - 1]))
    # 0.6: the 20 % .. 80 % part of the edge is 60 % of the step
    return float(0.6 * abs(step) / (times[1] - times[0]))


def _swing(include: Path, subcircuit: str, rails: tuple[float, float], load_ohm: float,
           engine: str) -> tuple[float, float]:
    levels = []
    for sign in (-1, 1):
        bench = _bench(include, subcircuit, rails,
                       f"VIN inp mid dc {sign * OVERDRIVE_V!r}\nVREF inn mid dc 0\nRL out mid {load_ohm!r}\n")
        levels.append(float(_operating_point(bench, engine).voltage("out")))
    return levels[0], levels[1]


def _common_mode(include: Path, subcircuit: str, rails: tuple[float, float], engine: str) -> tuple[float, float]:
    """Where the input offset (half the output error of a gain -1 bench) moves by CM_THRESHOLD_V."""
    from scipy.optimize import brentq

    vee, vcc = rails
    mid = (vcc + vee) / 2

    def error(common: float) -> float:
        # V(inp) = common, the gain -1 stage from VS = 2 common - mid holds V(out) at mid
        bench = _bench(include, subcircuit, rails,
                       f"VCM inp 0 dc {float(common)!r}\nVS s 0 dc {float(2 * common - mid)!r}\n"
                       "R1 s inn 10k\nR2 inn out 10k\n"
                       # start Newton at the intended state, not a saturated input pair's
                       # phase-reversed (latched) solution
                       f".nodeset v(out)={mid!r} v(inn)={float(common)!r}\n")
        return float(_operating_point(bench, engine).voltage("out")) - mid

    reference = error(mid)
    limits = []
    for rail in (vee, vcc):
        def shifted(common: float) -> float:
            return abs(error(common) - reference) / 2 - CM_THRESHOLD_V

        # the first crossing from mid-supply: a coarse scan, a fine scan of its step, then
        # Brent's method (past the edge a saturated pair may find other, latched solutions)
        limit, previous = rail, mid
        for common in np.linspace(mid, rail, 21)[1:]:
            if shifted(common) > 0:
                for fine in np.linspace(previous, common, 11)[1:]:
                    if shifted(fine) > 0:
                        limit = brentq(shifted, previous, fine, xtol=1e-7)
                        break
                    previous = fine
                break
            previous = common
        limits.append(float(limit))
    return limits[0], limits[1]


def measure_opamp(library: str | Path, subcircuit: str, rails: tuple[float, float], *,
                  load_ohm: float = 10e3, engine: str = "builtin") -> OpAmpFigures:
    """Measure A0, GBW, slew rate, output swing and common-mode range of an op-amp subcircuit.

    Parameters
    ----------
    library, subcircuit, rails, load_ohm, engine
        The ``.include``-able file, the subcircuit (pins ``inp inn vcc vee out``), ``(vee, vcc)`` in
        volts, the swing bench's load to mid-supply, ``"builtin"`` or ``"ngspice"``.
    """
    path = Path(library).resolve()
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    key = (digest, subcircuit.upper(), (float(rails[0]), float(rails[1])), float(load_ohm), engine)
    if key not in _CACHE:  # the same text measures the same wherever the file lies
        _CACHE[key] = _measure(path, *key[1:])
        if len(_CACHE) > _CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
    return replace(_CACHE[key], model=f"{path}:{subcircuit.upper()}")


#: measured figures by (file digest, subcircuit, rails, load, engine), oldest first
_CACHE: dict[tuple, OpAmpFigures] = {}
_CACHE_SIZE = 64


def _measure(include: Path, subcircuit: str, rails: tuple[float, float], load_ohm: float,
             engine: str) -> OpAmpFigures:
    if not rails[0] < rails[1]:
        raise AnalysisError(f"{subcircuit}: rails {rails} must be (vee, vcc) with vee < vcc")
    a0, gbw = _open_loop(include, subcircuit, rails, engine)
    rise, fall = _slew(include, subcircuit, rails, gbw, engine)
    return OpAmpFigures(model=f"{include}:{subcircuit}", rails=rails, load_ohm=load_ohm, a0=a0, gbw_hz=gbw,
                        slew_rise=rise, slew_fall=fall, swing=_swing(include, subcircuit, rails, load_ohm, engine),
                        common_mode=_common_mode(include, subcircuit, rails, engine), engine=engine)
