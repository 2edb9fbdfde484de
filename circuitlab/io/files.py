"""Atomic output files that never clobber an input.

Every file circuitlab writes goes through :func:`atomic_write_text` or
:func:`atomic_write_bytes`: the content is written to a temporary file in the
destination folder, flushed, and moved over the target with :func:`os.replace`,
so a reader never sees a half-written file and an interrupted run leaves the
old file intact.  Both refuse to write onto one of the ``inputs`` of the run.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

from circuitlab.errors import CircuitlabError

__all__ = ["atomic_write_text", "atomic_write_bytes", "same_file"]

PathLike = str | os.PathLike[str]


def same_file(first: PathLike, second: PathLike) -> bool:
    """Return whether two paths name the same file (after resolving links).

    Parameters
    ----------
    first, second
        Paths; they need not exist.

    Returns
    -------
    bool
        True when both exist and are the same inode, or when their resolved
        absolute paths are equal.
    """
    try:
        if os.path.exists(first) and os.path.exists(second):
            return os.path.samefile(first, second)
    except OSError:  # pragma: no cover - permission problems
        pass
    return Path(first).resolve() == Path(second).resolve()


def _check_not_input(path: PathLike, inputs: Iterable[PathLike]) -> None:
    for item in inputs:
        if same_file(path, item):
            raise CircuitlabError(
                f"refusing to overwrite the input file {os.fspath(item)!s}; "
                "choose another output path",
                source=os.fspath(path),
            )


def atomic_write_bytes(path: PathLike, data: bytes, *, inputs: Iterable[PathLike] = ()) -> Path:
    """Write ``data`` to ``path`` atomically.

    Parameters
    ----------
    path
        Destination file.  Its folder must exist.
    data
        Bytes to write.
    inputs
        Input files of the run; writing onto one of them raises.

    Returns
    -------
    pathlib.Path
        The destination path.

    Raises
    ------
    circuitlab.errors.CircuitlabError
        If ``path`` resolves to one of ``inputs``, or the folder does not exist,
        or the file cannot be written.
    """
    target = Path(path)
    _check_not_input(target, inputs)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise CircuitlabError(f"output folder {folder} does not exist", source=str(target))
    descriptor, temporary = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(descriptor, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        if target.exists():
            try:
                os.chmod(temporary, target.stat().st_mode & 0o777)
            except OSError:  # pragma: no cover
                pass
        else:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(temporary, 0o666 & ~umask)
        os.replace(temporary, target)
    except OSError as error:
        try:
            os.unlink(temporary)
        except OSError:
            pass
        raise CircuitlabError(f"cannot write output: {error.strerror}", source=str(target)) from None
    except BaseException:
        try:
            os.unlink(temporary)
        except OSError:
            pass
        raise
    return target


def atomic_write_text(
    path: PathLike, text: str, *, inputs: Iterable[PathLike] = (), encoding: str = "utf-8"
) -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_write_bytes`).

    Parameters
    ----------
    path
        Destination file.
    text
        Text to write; newlines are written as given.
    inputs
        Input files of the run; writing onto one of them raises
        :class:`circuitlab.errors.CircuitlabError`.
    encoding
        Text encoding (UTF-8 by default).

    Returns
    -------
    pathlib.Path
        The destination path.
    """
    return atomic_write_bytes(path, text.encode(encoding), inputs=inputs)
