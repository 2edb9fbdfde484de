"""Device equations over a batch axis: every sample's ``evaluate`` / ``limit`` of one device module.

A device module of :mod:`circuitlab.devices` is plain scalar Python that numba compiles (as
the transient kernel compiles it); here each module gets a compiled loop over the samples of a
batch, ``(m, nc)`` controls in and ``(m, no)`` currents, ``(m, no, nc)`` Jacobian blocks out.
A module numba cannot compile (a plug-in written with Python objects) is called sample by
sample in Python: the same numbers, slower.  Used by :mod:`circuitlab.tolerance.batched_bias`.
"""

from __future__ import annotations

import sys
import types
from typing import Any

import numpy as np

import circuitlab.analysis.jit_cache  # noqa: F401  (first: numba's cache goes to the user cache folder)

__all__ = ["evaluate_samples", "limit_samples"]

#: module name -> (evaluate loop, limit loop); None while a compiled loop is not available
_loops: dict[str, tuple[Any, Any] | None] = {}
_namespaces: dict[str, dict] = {}


def _namespace(module: types.ModuleType, numba: Any) -> dict:
    """The module's functions rebound to compiled callees (module numbers as literals)."""
    name = module.__name__
    if name in _namespaces:
        return _namespaces[name]
    namespace: dict = {}
    own = []
    for key, value in vars(module).items():
        if isinstance(value, types.ModuleType) or (isinstance(value, (int, float)) and not isinstance(value, bool)):
            namespace[key] = value
        elif isinstance(value, types.FunctionType):
            origin = value.__module__ or ""
            if origin != name and origin.startswith("circuitlab.devices") and origin in sys.modules:
                namespace[key] = _namespace(sys.modules[origin], numba)[value.__name__]
            else:
                own.append(key)
    _namespaces[name] = namespace
    for key in own:
        function = getattr(module, key)
        copy = types.FunctionType(function.__code__, namespace, function.__name__,
                                  function.__defaults__, function.__closure__)
        namespace[key] = numba.njit(nogil=True, inline="always")(copy)
    return namespace


def _compiled(module: Any) -> tuple[Any, Any] | None:
    """Compiled sample loops of ``module`` (None without numba or when it does not compile)."""
    name = getattr(module, "__name__", repr(module))
    if name in _loops:
        return _loops[name]
    _loops[name] = None
    try:
        import numba

        namespace = _namespace(module, numba)
        evaluate, limit = namespace["evaluate"], namespace["limit"]

        @numba.njit(nogil=True)
        def evaluate_loop(u, p, c, g, q, cq):  # pragma: no cover (compiled)
            for i in range(u.shape[0]):
                evaluate(u[i], p, c[i], g[i], q[i], cq[i])

        @numba.njit(nogil=True)
        def limit_loop(new, old, p, out):  # pragma: no cover (compiled)
            for i in range(new.shape[0]):
                limit(new[i], old[i], p, out[i])

        # compile now: a device numba cannot type falls back to Python here, not mid-run
        nc, no = len(module.CONTROLS), len(module.OUTPUTS)
        width = len(module.PARAMETER_NAMES)
        evaluate_loop(np.zeros((0, nc)), np.zeros(width), np.zeros((0, no)), np.zeros((0, no, nc)),
                      np.zeros((0, no)), np.zeros((0, no, nc)))
        limit_loop(np.zeros((0, nc)), np.zeros((0, nc)), np.zeros(width), np.zeros((0, nc)))
    except Exception:  # noqa: BLE001 (any failure to compile: the Python loop gives the same numbers)
        return None
    _loops[name] = (evaluate_loop, limit_loop)
    return _loops[name]


def evaluate_samples(module: Any, u: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Currents ``c (m, no)``, Jacobian ``dc/du (m, no, nc)`` and ``dq/du`` of one device for every sample.

    Parameters
    ----------
    module
        The device module (:data:`circuitlab.devices.DEVICES` ``[kind]``).
    u, p
        Controls ``(m, nc)``; the device's parameter row.
    """
    u = np.ascontiguousarray(u, dtype=float)
    p = np.ascontiguousarray(p, dtype=float)
    m, nc = u.shape
    no = len(module.OUTPUTS)
    c, q = np.zeros((m, no)), np.zeros((m, no))
    g, cq = np.zeros((m, no, nc)), np.zeros((m, no, nc))
    loops = _compiled(module)
    if loops is not None:
        loops[0](u, p, c, g, q, cq)
    else:
        for i in range(m):
            module.evaluate(u[i], p, c[i], g[i], q[i], cq[i])
    return c, g, cq


def limit_samples(module: Any, new: np.ndarray, old: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The limited controls ``(m, nc)`` (SPICE ``pnjlim`` for junctions) of every sample's Newton update.

    Parameters
    ----------
    module
        The device module.
    new, old, p
        Proposed and previous controls, ``(m, nc)``; the device's parameter row.
    """
    new = np.ascontiguousarray(new, dtype=float)
    old = np.ascontiguousarray(old, dtype=float)
    p = np.ascontiguousarray(p, dtype=float)
    out = np.empty_like(new)
    loops = _compiled(module)
    if loops is not None:
        loops[1](new, old, p, out)
    else:
        for i in range(new.shape[0]):
            module.limit(new[i], old[i], p, out[i])
    return out
