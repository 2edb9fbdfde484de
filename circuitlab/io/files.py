"""Atomic output files that never clobber an input, a design folder or a special file.

Every file circuitlab writes goes through :func:`atomic_write_text` or :func:`atomic_write_bytes`
(temporary file, flush, :func:`os.replace`; removed on an error, SIGINT and SIGTERM), and every
command calls :func:`check_output` / :func:`check_output_folder` before computing anything.  What
is refused, and the :data:`OUTPUT_MARKER` of circuitlab's own folders: docs/security.md, "Outputs".
"""

from __future__ import annotations

import contextlib
import os
import signal
import stat
import tempfile
import threading
from collections.abc import Iterable, Iterator
from pathlib import Path

from circuitlab.errors import CircuitlabError

__all__ = ["atomic_write_text", "atomic_write_bytes", "same_file", "check_output", "is_inside",
           "check_output_folder", "is_fresh_folder", "mark_output_folder", "design_folder_of", "OUTPUT_MARKER"]

PathLike = str | os.PathLike[str]

#: The file circuitlab writes into an output folder it creates (``report -o``, ``slip-compare -o``):
#: a non-empty folder without it is refused unless ``--force``.
OUTPUT_MARKER = ".circuitlab-output"
#: The installed package: nothing is written inside it.
PACKAGE_FOLDER = Path(__file__).resolve().parents[1]
_KINDS = ((stat.S_ISFIFO, "a named pipe (FIFO)"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"), (stat.S_ISDIR, "a folder"))


def same_file(first: PathLike, second: PathLike) -> bool:
    """Whether two paths name the same file: the same inode when both exist, else equal resolved paths.

    Parameters
    ----------
    first, second
        Paths; they need not exist.

    Examples
    --------
    >>> same_file("designs/../designs/slip_stage", "designs/slip_stage")
    True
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


def design_folder_of(path: PathLike) -> Path | None:
    """The design folder ``path`` is or lies in (the nearest folder holding ``design.toml``), or ``None``.

    Parameters
    ----------
    path
        A file or folder path; it need not exist.

    Examples
    --------
    >>> design_folder_of("designs/slip_stage/out.csv").name
    'slip_stage'
    """
    target = Path(path).expanduser().resolve()
    for folder in (target, *target.parents):
        if (folder / "design.toml").is_file():
            return folder
    return None


def _special_kind(path: Path) -> str | None:
    """What ``path`` is when it exists and is not a regular file (``"a named pipe (FIFO)"``...)."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return None
    return next((name for test, name in _KINDS if test(mode)), None)


def _check_place(target: Path, shown: str, folders: Iterable[PathLike | None], what: str) -> None:
    """Refuse a path inside a named folder, a design folder or the package."""
    for folder in folders:
        if folder is not None and is_inside(target, folder):
            raise CircuitlabError(
                f"refusing to write into the {what} {os.fspath(folder)!s}; "
                "choose an output path outside it", source=shown)
    design = design_folder_of(target)
    if design is not None:
        raise CircuitlabError(f"refusing to write into the design folder {design} (it holds "
                              "design.toml); choose an output path outside it", source=shown)
    if is_inside(target, PACKAGE_FOLDER):
        raise CircuitlabError(f"refusing to write into the circuitlab package {PACKAGE_FOLDER}; "
                              "choose an output path outside it", source=shown)


def check_output(path: PathLike | None, inputs: Iterable[PathLike | None] = (), *,
                 folders: Iterable[PathLike | None] = (), what: str = "design folder") -> Path | None:
    """Refuse an output file that would overwrite an input, land in a protected folder or not be a file.

    Every command calls this on each output before computing anything; the atomic writers check
    again when they write.  Paths are compared resolved, so a link to an input or a path through
    ``..`` is refused too (docs/security.md, "Outputs").

    Parameters
    ----------
    path
        The requested output path; ``None`` (no output asked for) passes and is returned.
    inputs, folders
        Every file the run reads, and folders the output may not lie in (``None`` entries skipped);
        any folder holding a ``design.toml`` and the circuitlab package are refused as well.
    what
        What the folders are, for the message.

    Raises
    ------
    circuitlab.errors.CircuitlabError
        One line naming the output and the input, folder or file kind (a FIFO, device, socket or
        folder at ``path``; a destination folder that does not exist or cannot be written).
    """
    if path is None:
        return None
    shown = os.fspath(path)
    for item in inputs:
        if item is not None and same_file(path, item):
            raise CircuitlabError(
                f"refusing to overwrite the input file {os.fspath(item)!s}; "
                "choose another output path",
                source=shown,
            )
    target = Path(path).expanduser()
    _check_place(target.resolve(), shown, folders, what)
    kind = _special_kind(target)
    if kind is not None or shown.endswith(("/", os.sep)):
        kind = kind or "a folder name (it ends in /)"
        raise CircuitlabError(f"the output path is {kind}, not a regular file; give a file name",
                              source=shown)
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise CircuitlabError(f"output folder {parent} does not exist", source=shown)
    if not os.access(parent, os.W_OK | os.X_OK):
        raise CircuitlabError(f"output folder {parent} cannot be written", source=shown)
    return Path(path)


def check_output_folder(path: PathLike, inputs: Iterable[PathLike | None] = (), *,
                        force: bool = False, folders: Iterable[PathLike | None] = (),
                        what: str = "design folder") -> Path:
    """Refuse an output folder before anything is computed; return it resolved (not created).

    Parameters
    ----------
    path
        The requested output folder (``report -o DIR``, ``slip-compare -o DIR``).
    inputs
        Every file the run reads: the folder may not be one of them, nor hold one
        directly (``slip-compare --netlist d/x.cir -o d`` is refused).
    force
        Accept an existing non-empty folder that circuitlab did not create (no
        :data:`OUTPUT_MARKER` in it).  Never lifts the other refusals.
    folders, what
        As :func:`check_output`.

    Returns
    -------
    pathlib.Path
        The resolved folder.

    Raises
    ------
    circuitlab.errors.CircuitlabError
        One line: the folder is an input or holds one, lies in a design folder or
        the package, is not a folder, has no existing parent, or is a non-empty
        folder circuitlab did not create and ``force`` is false.
    """
    shown = os.fspath(path)
    target = Path(path).expanduser().resolve()
    for item in inputs:
        if item is None:
            continue
        resolved = Path(item).expanduser().resolve()
        if resolved == target:
            raise CircuitlabError(f"refusing to use the input file {os.fspath(item)} as the output "
                                  "folder", source=shown)
        if resolved.parent == target:
            raise CircuitlabError(f"refusing to write into the folder of the input file "
                                  f"{os.fspath(item)}; choose an output folder of its own", source=shown)
    _check_place(target, shown, folders, what)
    kind = _special_kind(target)
    if target.exists() and kind != "a folder":
        raise CircuitlabError(f"the output folder path exists and is {kind or 'a file'}, not a folder",
                              source=shown)
    if not target.parent.is_dir():
        raise CircuitlabError(f"the folder {target.parent} that should hold the output folder does "
                              "not exist", source=shown)
    if target.is_dir():
        if not os.access(target, os.W_OK | os.X_OK):
            raise CircuitlabError("the output folder cannot be written", source=shown)
        entries = [entry.name for entry in os.scandir(target)]
        if entries and OUTPUT_MARKER not in entries and not force:
            raise CircuitlabError(
                f"refusing to write into the existing folder (it holds {len(entries)} entries and "
                "circuitlab did not create it); choose a new or empty folder, or add --force",
                source=shown)
    elif not os.access(target.parent, os.W_OK | os.X_OK):
        raise CircuitlabError(f"the folder {target.parent} cannot be written", source=shown)
    return target


def is_fresh_folder(path: PathLike) -> bool:
    """Whether ``path`` does not exist yet or is an empty folder (it will be circuitlab's).

    Parameters
    ----------
    path
        An output folder, before the command writes into it.

    Examples
    --------
    >>> is_fresh_folder("no/such/folder"), is_fresh_folder("designs")
    (True, False)
    """
    target = Path(path)
    return not target.exists() or (target.is_dir() and not any(os.scandir(target)))


def mark_output_folder(path: PathLike, *, command: str) -> Path | None:
    """Write :data:`OUTPUT_MARKER` into an output folder circuitlab created, so the next run may reuse it.

    Called after writing, for a folder :func:`is_fresh_folder` found new or empty before the run (a
    folder accepted with ``--force`` stays unmarked); returns the marker, or ``None`` without folder.

    Parameters
    ----------
    path, command
        The output folder, and the command that wrote it (for the marker text).

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     mark_output_folder(folder, command="report").name
    '.circuitlab-output'
    """
    target = Path(path)
    if not target.is_dir():
        return None
    return atomic_write_text(target / OUTPUT_MARKER,
                             f"written by circuitlab {command}: circuitlab may replace the files in "
                             "this folder\n")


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
    kind = _special_kind(target)
    if kind is not None:
        raise CircuitlabError(f"the output path is {kind}, not a regular file", source=str(target))
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise CircuitlabError(f"output folder {folder} does not exist", source=str(target))
    with _terminate_raises():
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
            _remove(temporary)
            raise CircuitlabError(f"cannot write output: {error.strerror}", source=str(target)) from None
        except BaseException:  # Ctrl-C, SIGTERM (see _terminate_raises): no temporary file left
            _remove(temporary)
            raise
    return target


def _remove(path: str) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


class _Terminated(SystemExit):
    """SIGTERM arrived while a temporary output file existed."""


@contextlib.contextmanager
def _terminate_raises() -> Iterator[None]:
    """While writing, SIGTERM raises (exit status 143) so the temporary file is removed.

    Python's default for SIGTERM ends the process at once, without ``finally``
    blocks.  The handler is installed only in the main thread and only over the
    default one (a program's own SIGTERM handler is left alone), and restored after.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    try:
        previous = signal.getsignal(signal.SIGTERM)
    except (AttributeError, ValueError):  # pragma: no cover - no SIGTERM on this platform
        yield
        return
    if previous not in (signal.SIG_DFL, None):
        yield
        return

    def terminate(_number: int, _frame: object) -> None:
        raise _Terminated(128 + signal.SIGTERM)

    signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def atomic_write_text(
    path: PathLike, text: str, *, inputs: Iterable[PathLike] = (), encoding: str = "utf-8"
) -> Path:
    """Write ``text`` (newlines as given) to ``path`` atomically; see :func:`atomic_write_bytes`.

    Parameters
    ----------
    path, text, encoding
        Destination file (returned), the text and its encoding.
    inputs
        Input files of the run; writing onto one of them raises :class:`circuitlab.errors.CircuitlabError`.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     atomic_write_text(Path(folder) / "out.txt", "a\\nb\\n").read_text()
    'a\\nb\\n'
    """
    return atomic_write_bytes(path, text.encode(encoding), inputs=inputs)
