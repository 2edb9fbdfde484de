"""Atomic output files that never clobber an input.

Every file circuitlab writes goes through :func:`atomic_write_text` or
:func:`atomic_write_bytes`: the content is written to a temporary file in the
destination folder, flushed, and moved over the target with :func:`os.replace`,
so a reader never sees a half-written file and an interrupted run leaves the
old file intact.  Both refuse to write onto one of the ``inputs`` of the run.

Commands call :func:`check_output` on every output path before they compute
anything: it refuses a path that is one of the run's input files (the main
netlist, every ``.include`` file, ``PWL(file=...)`` data, ``design.toml``, a
BOM; see :attr:`circuitlab.netlist.circuit.Circuit.input_files`) or that lies
inside a design folder, comparing resolved paths (symbolic links and ``..``
followed), with a one-line error.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

from circuitlab.errors import CircuitlabError

__all__ = ["atomic_write_text", "atomic_write_bytes", "same_file", "check_output", "is_inside"]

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


def is_inside(path: PathLike, folder: PathLike) -> bool:
    """Return whether ``path`` is ``folder`` or lies inside it (after resolving links and ``..``).

    Parameters
    ----------
    path, folder
        Paths; they need not exist.

    Returns
    -------
    bool

    Examples
    --------
    >>> is_inside("designs/slip_stage/../slip_stage/x.csv", "designs/slip_stage")
    True
    >>> is_inside("designs/lib/tl074.lib", "designs/slip_stage")
    False
    """
    target = Path(path).expanduser().resolve()
    base = Path(folder).expanduser().resolve()
    return target == base or base in target.parents


def check_output(path: PathLike | None, inputs: Iterable[PathLike | None] = (), *,
                 folders: Iterable[PathLike | None] = (), what: str = "design folder") -> Path | None:
    """Refuse an output path that would overwrite an input or write into a design folder.

    Every command calls this on each of its output paths before it computes
    anything (the atomic writers check ``inputs`` again when they write).

    Parameters
    ----------
    path
        The requested output path; ``None`` (no output asked for) passes.
    inputs
        Every file the run reads (``None`` entries are skipped).  The output
        may not be the same file as any of them: resolved paths are compared,
        so a symbolic link to an input or a path through ``..`` is refused too.
    folders
        Folders the output may not lie in (the design folder of a design
        command; ``None`` entries are skipped).
    what
        What the folders are, for the message.

    Returns
    -------
    pathlib.Path or None
        ``path`` as a :class:`~pathlib.Path` (``None`` for ``None``).

    Raises
    ------
    circuitlab.errors.CircuitlabError
        One line naming the output path and the input file or folder.
    """
    if path is None:
        return None
    for item in inputs:
        if item is not None and same_file(path, item):
            raise CircuitlabError(
                f"refusing to overwrite the input file {os.fspath(item)!s}; "
                "choose another output path",
                source=os.fspath(path),
            )
    for folder in folders:
        if folder is not None and is_inside(path, folder):
            raise CircuitlabError(
                f"refusing to write into the {what} {os.fspath(folder)!s}; "
                "choose an output path outside it",
                source=os.fspath(path),
            )
    return Path(path)


def _check_not_input(path: PathLike, inputs: Iterable[PathLike]) -> None:
    check_output(path, inputs)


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
