"""The compiled kernels built ahead of time, when the installation has them and they are current.

``setup.py`` compiles the time loop (:mod:`circuitlab.analysis.tran_kernel`), the CSV writer
(:mod:`circuitlab.analysis.csv_kernel`) and the sparse LU refactorization
(:mod:`circuitlab.analysis.sparse_kernel`, real and complex: :data:`LU_EXPORTS`) with numba's
``pycc`` into :data:`EXTENSION`, with a fingerprint of their sources; :func:`load` returns it
only when the fingerprint matches the installed sources (else numba compiles them just in
time), without importing numba.  Why and what it saves: docs/simulation.md, "What a first run
costs".
"""

from __future__ import annotations

import importlib
import os
import zlib
from pathlib import Path
from types import ModuleType

import numpy as np

__all__ = ["EXTENSION", "SOURCES", "RUN_ARGUMENTS", "RUN_SPARSE_ARGUMENTS", "FORMAT_ARGUMENTS",
           "LU_EXPORTS", "device_sources", "sources_fingerprint", "load", "checked_run", "format_table",
           "lu_kernels"]

#: Name of the extension module setup.py builds.
EXTENSION = "circuitlab.analysis._precompiled_kernels"

#: Files (in this package) whose text is compiled into the kernels (and the argument types);
#: every module of :mod:`circuitlab.devices` is compiled in too (:data:`DEVICE_FOLDER`).
SOURCES = ("tran_kernel.py", "tran_state.py", "waveforms.py", "csv_kernel.py", "sparse_kernel.py",
           "precompiled.py")

_F1, _F2, _F3, _I1 = "float64[::1]", "float64[:, ::1]", "float64[:, :, ::1]", "int64[::1]"
_I2 = "int64[:, ::1]"
_C1, _C2 = "complex128[::1]", "complex128[:, ::1]"

#: numba types of the arguments of :func:`circuitlab.analysis.tran_kernel.run`, in order
#: (every array C-contiguous); setup.py compiles the loop for exactly these.
RUN_ARGUMENTS = (
    (_F2,) * 5                                     # G C E U N
    + (_I1,) * 4                                   # dyn plus minus kinds
    + (_F2, _I1, _I1, _I1, _F1, _I1)               # dev_par ctrl_off out_off lte_port gref gref_ctrl
    + (_I1, _F2, _I1, _I1, _I1, _F1, _F1, _I1)     # src_kind src_par src_off src_len src_reset
                                                   # pwl_t pwl_v src_cursor
    + (_F1, _F1, _I1)                              # abstol_dyn opts iopts
    + (_F1, _I1, _F2, _F1, _F1, _F2, _F2, _F1)     # fstate istate y_hist ydot h_hist u_hist q_hist iq
    + (_F1,) + (_F3,) * 9                          # c_key and the nine projection caches
    + (_F1, _F2, _I1, "float64")                   # out_t out_v outs t_chunk
)

#: numba types of the arguments of :func:`circuitlab.analysis.tran_kernel.run_sparse`, in order.
RUN_SPARSE_ARGUMENTS = (
    (_I2, _I1, _F1) * 2 + (_F2, _I2, _I2)          # Lp Li Lv Up Ui Uv Ud perm_r perm_c
    + (_I1, _I1, _F1) * 2                          # Ep Ei Ev (sources) Cp Ci Cv (C[:, dyn])
    + (_I1,) * 4                                   # dyn plus minus kinds
    + RUN_ARGUMENTS[9:34]                          # dev_par ... iq, as run
    + (_F1,) + (_F3,) * 3 + (_F1,) * 3             # c_key c_s c_yz c_zo x_lin b w
    + (_F1, _F2, _I1, "float64")                   # out_t out_v outs t_chunk
)

#: numba types of the arguments of the CSV writer's loop (table, output buffer).
FORMAT_ARGUMENTS = (_F2, "uint8[::1]")


def _lu_signatures(x1: str, x2: str, s1: str) -> dict[str, tuple[str, tuple[str, ...]]]:
    """Result and argument types of :mod:`circuitlab.analysis.sparse_kernel`'s functions for
    values of type ``x1`` (vectors) / ``x2`` (matrices) and complex frequencies ``s1``."""
    factors = (_I1, _I1, x1, _I1, _I1, x1, x1)    # pinv Lp Li Lx Up Ui Ux Ud (after q / pinv)
    return {
        "factor": ("int64", (_I1, _I1, x1, _I1, "float64", _I1, _I1, _I1, x1, _I1, _I1, x1, x1, x1,
                             _I1, _I1, _I1)),
        "refactor": ("int64", (_I1, _I1, x1, _I1, _I1) + factors + (x1, "float64")),
        "solve": ("int64", (_I1, _I1) + factors + (x1, x1, x1, "int64")),
        "condition": ("float64", (_I1, _I1, x1, _I1, _I1) + factors + (x1,) * 5 + (_F1, _F1)),
        "sweep": ("int64", (_I1, _I1, _F1, _F1, s1, x2, _I1, "float64", _I1, _I1) + factors
                  + (x2, _I1, _F1, "int64")),
    }


#: The sparse LU kernels setup.py compiles: export name -> (function of
#: :mod:`circuitlab.analysis.sparse_kernel`, result type, argument types); a real and a complex
#: version of each.
LU_EXPORTS = {f"lu_{name}_{kind}": (name, *types)
              for kind, signatures in (("real", _lu_signatures(_F1, _F2, _F1)),
                                       ("complex", _lu_signatures(_C1, _C2, _C1)))
              for name, types in signatures.items()}
#: the column ordering takes only the pattern: one export for both kinds
LU_EXPORTS["lu_order"] = ("order", "int64", (_I1, _I1, "int64", "int64", _I1))

_DTYPES = {"float64": np.dtype(np.float64), "int64": np.dtype(np.int64), "uint8": np.dtype(np.uint8),
           "complex128": np.dtype(np.complex128)}
_FOLDER = Path(__file__).resolve().parent
#: the device modules' folder, relative to :data:`SOURCES`' folder
DEVICE_FOLDER = Path("..") / "devices"
_loaded: list[ModuleType | None] = []


def device_sources(folder: Path = _FOLDER) -> tuple[str, ...]:
    """The device modules' files, as paths relative to ``folder`` (``../devices/diode.py``, ...).

    Parameters
    ----------
    folder
        The folder of the kernel sources (this package's by default).

    Examples
    --------
    >>> "../devices/diode.py" in device_sources()
    True
    """
    return tuple(sorted((DEVICE_FOLDER / path.name).as_posix()
                        for path in (folder / DEVICE_FOLDER).glob("*.py")))


def sources_fingerprint(folder: Path = _FOLDER) -> int:
    """A 56-bit hash of the kernel sources (:data:`SOURCES`, and the device modules) in ``folder``.

    Parameters
    ----------
    folder
        The folder holding the sources (this package's by default; devices in its sibling).

    Examples
    --------
    >>> 0 <= sources_fingerprint() < 2**56
    True
    """
    # CRC-32 and Adler-32 of the same bytes, 56 bits together: below 2**56, so it fits the int64
    # the extension's fingerprint() returns (setup.py).  A check that the build is current, not
    # a signature (whoever can edit the sources can edit the build); zlib, not hashlib, because
    # importing hashlib costs a short command about 4 ms
    crc, adler = 0, 1
    for name in SOURCES + device_sources(folder):
        for chunk in (name.encode(), (folder / name).read_bytes().replace(b"\r\n", b"\n")):
            crc, adler = zlib.crc32(chunk, crc), zlib.adler32(chunk, adler)
    return ((crc << 24) ^ adler) & (2**56 - 1)


def load() -> ModuleType | None:
    """The ahead-of-time kernels, or None (not built, built from other sources, or disabled).

    Returns
    -------
    types.ModuleType or None
        The extension: ``run``, ``run_sparse`` (as in :mod:`circuitlab.analysis.tran_kernel`),
        ``format_table(table, buffer)`` (the loop of the CSV writer), the LU kernels
        (:func:`lu_kernels`) and ``fingerprint()``.
    """
    if os.environ.get("CIRCUITLAB_KERNELS", "").strip().lower() == "jit":
        return None
    if not _loaded:
        try:
            module = importlib.import_module(EXTENSION)
            current = module.fingerprint() == sources_fingerprint()
        except (ImportError, OSError, AttributeError):
            module, current = None, False
        _loaded.append(module if current else None)
    return _loaded[0]


def _check(arguments: tuple, types: tuple[str, ...]) -> None:
    """Refuse arguments the ahead-of-time build was not compiled for.

    Unlike numba's dispatcher, a pycc function does not check its arguments: a
    float32 or Fortran-ordered array would be read as the wrong memory.
    """
    if len(arguments) != len(types):
        raise TypeError(f"expected {len(types)} arguments, got {len(arguments)}")
    for index, (value, kind) in enumerate(zip(arguments, types)):
        name, _, shape = kind.partition("[")
        if not shape:
            if not isinstance(value, (float, int)):
                raise TypeError(f"argument {index}: expected a {name}, got {type(value).__name__}")
            continue
        if not (isinstance(value, np.ndarray) and value.dtype == _DTYPES[name]
                and value.ndim == shape.count(",") + 1 and value.flags.c_contiguous):
            raise TypeError(f"argument {index}: expected a C-contiguous {kind} array, got "
                            f"{getattr(value, 'dtype', type(value).__name__)} "
                            f"{getattr(value, 'shape', '')}")


def checked_run(module: ModuleType, *, sparse: bool = False):
    """``module.run`` behind a check of its arguments' types (:data:`RUN_ARGUMENTS`).

    Parameters
    ----------
    module, sparse
        The module :func:`load` returned; ``module.run_sparse`` (:data:`RUN_SPARSE_ARGUMENTS`) instead.
    """
    types, function = (RUN_SPARSE_ARGUMENTS, module.run_sparse) if sparse else (RUN_ARGUMENTS, module.run)

    def run(*arguments):  # noqa: ANN002, ANN202
        _check(arguments, types)
        return function(*arguments)

    return run


def lu_kernels(module: ModuleType, kind: str) -> dict:
    """The sparse LU kernels of the build for ``kind`` ``"real"`` or ``"complex"`` values.

    Parameters
    ----------
    module
        The module :func:`load` returned.
    kind
        ``"real"`` or ``"complex"``.

    Returns
    -------
    dict
        ``factor``, ``refactor``, ``solve``, ``condition``, ``sweep``, ``order``: callables taking the
        arguments of :mod:`circuitlab.analysis.sparse_kernel`'s functions, types checked.

    Examples
    --------
    >>> import types
    >>> kernels = lu_kernels(types.SimpleNamespace(**dict.fromkeys(LU_EXPORTS, print)), "real")  # a stand-in build
    >>> sorted(kernels)
    ['condition', 'factor', 'order', 'refactor', 'solve', 'sweep']
    >>> kernels["solve"](1.0)
    Traceback (most recent call last):
    ...
    TypeError: expected ... arguments, got 1
    """
    kernels = {}
    for export, (name, _result, types) in LU_EXPORTS.items():
        if export.endswith("_" + kind) or export == "lu_order":
            kernels[name] = _checked(getattr(module, export), types)
    return kernels


def _checked(function, types: tuple[str, ...]):
    def call(*arguments):  # noqa: ANN002, ANN202
        _check(arguments, types)
        return function(*arguments)

    return call


def format_table(table: np.ndarray) -> str | None:
    """CSV body (one ``%.10g`` line per row) of a 2-D float array by the ahead-of-time build.

    As :func:`circuitlab.analysis.csv_kernel.format_table` writes it; None without that build.

    Parameters
    ----------
    table
        Array of shape ``(rows, columns)``.
    """
    module = load()
    if module is None:
        return None
    table = np.ascontiguousarray(table, dtype=float)
    if table.ndim != 2:
        raise ValueError("format_table needs a 2-D array")
    buffer = np.empty(table.size * 18 + table.shape[0] + 16, dtype=np.uint8)  # as csv_kernel
    _check((table, buffer), FORMAT_ARGUMENTS)
    length = module.format_table(table, buffer)
    return buffer[:length].tobytes().decode("ascii")
