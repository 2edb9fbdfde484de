"""Reading input files that other people wrote: regular files only, never more than a budget.

A design.toml or a recording may name, or be, a FIFO (reading blocks forever), a device
(``/dev/zero`` never ends) or a folder.  :func:`open_input` opens the path without blocking,
checks on the open descriptor that it is a regular file and that its size fits the
``input_bytes`` budget (:mod:`circuitlab.budgets`), and only then reads it; the same
descriptor is read, so the file cannot be swapped for a FIFO between the check and the read.
Every refusal is one line naming the file.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from circuitlab.budgets import file_kind, require
from circuitlab.errors import CircuitlabError

__all__ = ["read_input_bytes", "read_input_text", "input_size"]




def _open(path: Path, what: str) -> tuple[int, int]:
    """``(descriptor, size)`` of a regular file within the ``input_bytes`` budget."""
    source = str(path)
    try:
        mode = os.stat(path).st_mode  # stat never blocks, even on a FIFO
    except FileNotFoundError:
        raise FileNotFoundError(2, "no such file", source) from None
    if not stat.S_ISREG(mode):
        raise CircuitlabError(f"{file_kind(mode)}, not a {what} file (only regular files are read)",
                              source=source)
    descriptor = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    try:
        status = os.fstat(descriptor)
        if not stat.S_ISREG(status.st_mode):
            raise CircuitlabError(f"{file_kind(status.st_mode)}, not a {what} file (only regular files "
                                  "are read)", source=source)
        require("input_bytes", status.st_size, f"reading this {what} file", source=source)
    except BaseException:
        os.close(descriptor)
        raise
    return descriptor, status.st_size


def input_size(path: str | os.PathLike[str], *, what: str) -> int:
    """Size in bytes of the regular file ``path``, checked against the ``input_bytes`` budget.

    Parameters
    ----------
    path, what
        The file, and what it is for messages (``"netlist"``).

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    circuitlab.errors.CircuitlabError
        One line naming the file: a folder, FIFO, device or socket.
    circuitlab.budgets.BudgetError
        A file larger than the budget.

    Examples
    --------
    >>> input_size("designs/accelerometer_rc/design.toml", what="design.toml") > 0
    True
    """
    descriptor, size = _open(Path(path), what)
    os.close(descriptor)
    return size


def read_input_bytes(path: str | os.PathLike[str], *, what: str) -> bytes:
    """The bytes of the regular file ``path``, refused as by :func:`input_size` or when it grew past the budget while read.

    Parameters
    ----------
    path, what
        The file, and what it is for messages (``"recording"``, ``"design.toml"``).

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     _ = Path(folder, "trace.bin").write_bytes(bytes(3))
    ...     read_input_bytes(Path(folder, "trace.bin"), what="recording")
    b'\\x00\\x00\\x00'
    """
    path = Path(path)
    descriptor, size = _open(path, what)
    with os.fdopen(descriptor, "rb") as handle:
        data = handle.read(size + 1)  # a file growing while read is cut at the budget below
    require("input_bytes", len(data), f"reading this {what} file", source=str(path))
    return data


def read_input_text(path: str | os.PathLike[str], *, what: str, encoding: str = "utf-8") -> str:
    """The text of the regular file ``path`` (:func:`read_input_bytes`, then decoded or refused in one line).

    Parameters
    ----------
    path, what
        The file, and what it is for messages (``"design.toml"``).
    encoding
        Text encoding (``"utf-8-sig"`` also drops a byte-order mark).

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     _ = Path(folder, "design.toml").write_bytes("\\ufeffa = 1\\n".encode("utf-8"))
    ...     read_input_text(Path(folder, "design.toml"), what="design.toml", encoding="utf-8-sig")
    'a = 1\\n'
    """
    data = read_input_bytes(path, what=what)
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as error:
        raise CircuitlabError(f"not {encoding.upper().replace('-SIG', '')} text (byte {error.start})",
                              source=str(path)) from None
