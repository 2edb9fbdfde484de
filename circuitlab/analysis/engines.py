"""The ``engine=`` choice of every analysis function: built-in solvers or ngspice.

Each analysis (operating point, DC sweep, AC, transient, noise) takes ``engine="builtin"``
(default) or ``engine="ngspice"``; with ngspice every option either reaches the ngspice run or
is refused here in one line naming the engine and the option, never silently dropped.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from circuitlab.errors import EngineError

__all__ = ["ENGINES", "check_engine", "refuse_options", "ngspice_circuit"]

#: the engines every analysis function accepts
ENGINES = ("builtin", "ngspice")


def check_engine(engine: str) -> str:
    """``engine`` if it is one of :data:`ENGINES`, else a one-line :class:`EngineError`.

    Parameters
    ----------
    engine
        The requested engine name (case-sensitive).

    Returns
    -------
    str
        ``engine``.

    Raises
    ------
    EngineError
        For any other name.

    Examples
    --------
    >>> check_engine("ngspice")
    'ngspice'
    >>> check_engine("spectre")
    Traceback (most recent call last):
    ...
    circuitlab.errors.EngineError: unknown engine 'spectre' (choose 'builtin' or 'ngspice')
    """
    if engine not in ENGINES:
        raise EngineError(f"unknown engine {engine!r} (choose {' or '.join(map(repr, ENGINES))})")
    return engine


def refuse_options(analysis: str, given: Mapping[str, Any], *, engine: str = "ngspice",
                   why: Mapping[str, str] | None = None) -> None:
    """Refuse the options of ``given`` that are set (not ``None``/``False``/empty) for ``engine``.

    Parameters
    ----------
    analysis
        The analysis function, for the message (``"ac_analysis"``).
    given
        Option name -> value the caller passed; unset values pass.
    engine
        The engine that cannot honour them.
    why
        Option name -> a short reason or alternative, appended to the message.

    Examples
    --------
    >>> refuse_options("transient", {"waveforms": None, "stats": True})
    Traceback (most recent call last):
    circuitlab.errors.EngineError: the ngspice engine cannot honour stats= of transient; use engine="builtin"
    """
    for name, value in given.items():
        if value is None or value is False or (isinstance(value, (Mapping, tuple, list)) and not value):
            continue
        reason = (why or {}).get(name)
        raise EngineError(f"the {engine} engine cannot honour {name}= of {analysis}"
                          + (f": {reason}" if reason else "; use engine=\"builtin\""))


def ngspice_circuit(circuit: Any, values: Mapping[str, Any] | None, analysis: str) -> Any:
    """The :class:`~circuitlab.netlist.circuit.Circuit` an ngspice run gets, ``values`` applied.

    Parameters
    ----------
    circuit, values, analysis
        The circuit the analysis was given; overrides (name -> scalar) or None; its name.

    Raises
    ------
    EngineError
        A flattened circuit (ngspice reads the netlist), array values (batches are built-in).
    """
    from circuitlab.netlist.circuit import Circuit

    if not isinstance(circuit, Circuit):
        raise EngineError(f"the ngspice engine needs a Circuit, not a {type(circuit).__name__}, "
                          f"for {analysis} (pass the circuit before flattening)")
    if not values:
        return circuit
    batched = [name for name, value in values.items() if _is_array(value)]
    if batched:
        raise EngineError(f"the ngspice engine cannot honour values= with arrays ({', '.join(batched)}) "
                          f"of {analysis}: a batch axis is a built-in feature; use engine=\"builtin\"")
    return circuit.with_values(dict(values))


def _is_array(value: Any) -> bool:
    import numpy as np

    return isinstance(value, (np.ndarray, list, tuple)) and np.ndim(value) > 0



#: the built-in transient's integration methods by their ngspice names
_NGSPICE_METHODS = {"trapezoidal": "trap", "trap": "trap", "bdf2": "gear", "gear": "gear", "gear2": "gear"}


def ngspice_transient(circuit: Any, *, stop: float | None, step: float | None, start: float,
                      max_step: float | None, nodes: Any, method: str, uic: bool | None,
                      values: Mapping[str, Any] | None, timeout: float | None,
                      progress: Any, refused: Mapping[str, Any]) -> Any:
    """:func:`circuitlab.analysis.tran.transient` with ``engine="ngspice"``.

    ``progress`` is called with 0 before the run and 1 after it (ngspice reports
    nothing in between).  ``refused`` are the built-in options the caller set
    (initial conditions, waveforms, tolerances, Newton limit): each is refused in
    one line naming it.
    """
    from circuitlab.analysis.ngspice import DEFAULT_TIMEOUT, ngspice_tran

    refuse_options("transient", refused, why={
        "initial_conditions": "write an .ic card in the netlist",
        "waveforms": "write the source's waveform in the netlist",
    })
    if stop is None or step is None:
        raise EngineError("the ngspice engine needs stop= and step= of transient, or a .tran card")
    if method.lower() not in _NGSPICE_METHODS:
        raise EngineError(f"unknown integration method {method!r} (use 'trapezoidal' or 'bdf2')")
    if progress is not None:
        progress(0.0)
    result = ngspice_tran(ngspice_circuit(circuit, values, "transient"), stop=float(stop), step=float(step),
                          nodes=nodes, start=float(start), max_step=max_step, uic=bool(uic),
                          method=None if method == "trapezoidal" else _NGSPICE_METHODS[method.lower()],
                          timeout=DEFAULT_TIMEOUT if timeout is None else timeout)
    if progress is not None:
        progress(1.0)
    return result
