"""Resource budgets checked before work starts.

A netlist, design folder, BOM, recording or command-line number can ask for an
arbitrary amount of work.  Every quantity that grows with such user input is
checked against a budget *before* anything is allocated or read, and a refusal
is one line naming the budget and how to raise it::

    t.cir:3: X1: the circuit would have 2,097,152 elements after subcircuit
    expansion, over the 'elements' budget of 200,000 (raise it with
    CIRCUITLAB_MAX_ELEMENTS=...)

Each budget is read from its environment variable at the moment it is checked
(so a test or a user can raise it for one run); the table of budgets is
:data:`BUDGETS` and docs/security.md lists them.
"""

from __future__ import annotations

import math
import os
import stat
from pathlib import Path

from circuitlab.data_classes import dataclass
from circuitlab.errors import CircuitlabError

__all__ = [
    "Budget", "BudgetError", "InputFileError", "BUDGETS", "limit", "require", "require_memory",
    "format_bytes", "file_kind", "check_input_file", "read_input_file",
]


class BudgetError(CircuitlabError):
    """A job that would exceed a resource budget (refused before any work)."""


class InputFileError(CircuitlabError):
    """An input path that is missing, or is not a regular file (a folder, device, FIFO, socket)."""


@dataclass(frozen=True)
class Budget:
    """One resource limit.

    Parameters
    ----------
    name
        Short name used in messages (``"memory"``).
    default
        Value used when the environment variable is not set.
    env
        Environment variable that overrides ``default``.
    unit
        ``"bytes"`` (messages print KiB/MiB/GiB) or a plural noun.
    description
        What is counted, for docs/security.md and ``--help`` texts.
    """

    name: str
    default: int
    env: str
    unit: str
    description: str


_GIB = 2**30
_MIB = 2**20

#: Every budget, by name.  Defaults let every shipped design, benchmark and notebook run.
BUDGETS: dict[str, Budget] = {
    budget.name: budget
    for budget in (
        Budget("memory", 4 * _GIB, "CIRCUITLAB_MAX_MEMORY", "bytes",
               "estimated size of any one allocation that grows with user numbers "
               "(matrices, Monte Carlo samples, sweep grids, transient output, trial batches)"),
        Budget("input_bytes", 16 * _MIB, "CIRCUITLAB_MAX_INPUT_BYTES", "bytes",
               "size of one input file (netlist, design.toml, BOM, recording, PWL file)"),
        Budget("include_bytes", 64 * _MIB, "CIRCUITLAB_MAX_INCLUDE_BYTES", "bytes",
               "total bytes read through .include/.lib by one netlist"),
        Budget("include_files", 1_000, "CIRCUITLAB_MAX_INCLUDE_FILES", "file reads",
               "number of .include/.lib file reads by one netlist"),
        Budget("include_depth", 16, "CIRCUITLAB_MAX_INCLUDE_DEPTH", "levels",
               "nesting depth of .include/.lib"),
        Budget("elements", 200_000, "CIRCUITLAB_MAX_ELEMENTS", "elements",
               "elements after subcircuit expansion (counted before expanding)"),
        Budget("unknowns", 100_000, "CIRCUITLAB_MAX_UNKNOWNS", "unknowns",
               "MNA unknowns (node voltages and branch currents) of one circuit, counted before "
               "expanding subcircuits: large circuits are assembled and factored as sparse matrices "
               "(memory checked from their nonzeros and estimated LU fill), the transient and batched "
               "analyses still take n^2 memory"),
        Budget("workers", 64, "CIRCUITLAB_MAX_WORKERS", "workers",
               "parallel worker processes or threads of one job"),
        # --- job sizes: how much one command or API call may ask for (see docs/security.md)
        Budget("sweep_points", 1_000_000, "CIRCUITLAB_MAX_SWEEP_POINTS", "points",
               "points of one DC sweep, or value combinations of one sweep family"),
        Budget("trials", 10_000, "CIRCUITLAB_MAX_TRIALS", "trials",
               "synthetic slip trials rendered by one job (scoring and calibration)"),
    )
}


def limit(name: str) -> int:
    """Current value of budget ``name`` (its environment variable, else the default).

    Parameters
    ----------
    name
        A key of :data:`BUDGETS`; :class:`BudgetError` if its variable is not a positive integer.
    """
    budget = BUDGETS[name]
    text = os.environ.get(budget.env)
    if text is None or not text.strip():
        return budget.default
    try:
        value = float(text.strip())
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value < 1 or value != int(value):
        raise BudgetError(f"{budget.env}={text!r} must be a positive whole number of {budget.unit}")
    return int(value)


def format_bytes(nbytes: float) -> str:
    """A size with binary prefixes and one decimal.

    Parameters
    ----------
    nbytes
        A size in bytes.

    Examples
    --------
    >>> format_bytes(1536), format_bytes(3 * 2**30)
    ('1.5 KiB', '3.0 GiB')
    """
    if nbytes >= 2**50:  # three digits past a PiB, not hundreds
        return f"{nbytes / _GIB:.3g} GiB"
    for unit, size in (("GiB", _GIB), ("MiB", _MIB), ("KiB", 2**10)):
        if nbytes >= size:
            return f"{nbytes / size:.1f} {unit}"
    return f"{int(nbytes)} B"


def _amount(name: str, amount: float) -> str:
    if BUDGETS[name].unit == "bytes":
        return format_bytes(amount)
    return f"{amount:,.0f}" if amount < 1e15 else f"{amount:.3g}"


def require(name: str, amount: float, what: str, *, source: str | None = None,
            line: int | None = None, element: str | None = None) -> None:
    """Refuse ``amount`` of budget ``name`` when it exceeds the limit.

    Parameters
    ----------
    name
        A key of :data:`BUDGETS`.
    amount
        What the job would use (a float, so products of user numbers cannot overflow).
    what
        The job, completing "``what`` would need ...", e.g. ``"the AC solve"``.
    source, line, element
        Location of the input that asked for it, when there is one.

    Raises
    ------
    BudgetError
        One line: what, how much, the budget and the environment variable raising it.

    Examples
    --------
    >>> require("elements", 1e12, "a huge circuit")
    Traceback (most recent call last):
        ...
    circuitlab.budgets.BudgetError: a huge circuit would need 1,000,000,000,000 elements, over the 'elements' budget of ... (raise it with CIRCUITLAB_MAX_ELEMENTS=...)
    """
    budget = BUDGETS[name]
    cap = limit(name)
    if not (amount <= cap):  # also refuses NaN
        raise BudgetError(
            f"{what} would need {_amount(name, amount)} {'' if budget.unit == 'bytes' else budget.unit}"
            .rstrip()
            + f", over the '{name}' budget of {_amount(name, cap)}"
            f" (raise it with {budget.env}=...)",
            source=source, line=line, element=element,
        )


def require_memory(nbytes: float, what: str, **location: str | int | None) -> None:
    """Shorthand for ``require("memory", nbytes, what, ...)``.

    Parameters
    ----------
    nbytes
        Estimated size of the allocation.
    what
        The job, as for :func:`require`.
    **location
        ``source``, ``line``, ``element`` as for :func:`require`.

    Examples
    --------
    >>> require_memory(1e15, "the test matrix")
    Traceback (most recent call last):
    circuitlab.budgets.BudgetError: the test matrix would need 931322.6 GiB, over the 'memory' budget of ... (raise it with CIRCUITLAB_MAX_MEMORY=...)
    """
    require("memory", nbytes, what, **location)  # type: ignore[arg-type]


# ------------------------------------------------------------------ input files
def file_kind(mode: int) -> str | None:
    """What a file that is not regular is, in words (``None`` for a regular file).

    The one classifier of every reader of user files (netlists, designs, recordings, BOMs).

    Parameters
    ----------
    mode
        ``st_mode`` of the file's ``os.stat`` result.

    Examples
    --------
    >>> import stat
    >>> file_kind(stat.S_IFDIR), file_kind(stat.S_IFREG)
    ('a folder', None)
    """
    if stat.S_ISREG(mode):
        return None
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a named pipe (FIFO)"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def check_input_file(path: str | Path, what: str, *, budget: str = "input_bytes",
                     source: str | None = None, line: int | None = None,
                     element: str | None = None) -> int:
    """Size in bytes of the regular file ``path``, refused before it is opened otherwise.

    Parameters
    ----------
    path, what, budget, source, line, element
        The file, its words for messages, a key of :data:`BUDGETS`, the card naming it (if any).

    Raises
    ------
    InputFileError, BudgetError
        ``path`` is missing, unreadable or not a regular file; larger than ``budget``.
    """
    # os.stat alone (links followed): a named pipe or a device is refused without blocking on it
    location = {"source": source, "line": line, "element": element}
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise InputFileError(f"{what} not found", **location) from None
    except OSError as error:
        raise InputFileError(f"{what} cannot be read ({error.strerror or error})", **location) from None
    kind = file_kind(info.st_mode)
    if kind is not None:
        raise InputFileError(f"{what} is {kind}, not a regular file", **location)
    require(budget, info.st_size, f"reading {what}", **location)
    return info.st_size


def read_input_file(path: str | Path, what: str, *, budget: str = "input_bytes",
                    stream: bool = False, source: str | None = None, line: int | None = None,
                    element: str | None = None) -> bytes:
    """The bytes of the regular file ``path``, never more than the ``budget`` allows.

    The file is checked with :func:`check_input_file`, then opened without
    blocking (``O_NONBLOCK``, so a file swapped for a FIFO in between cannot
    hang the read), checked again on the open descriptor, and read up to the
    budget plus one byte: a file that grows while it is read is refused too.

    Parameters
    ----------
    path, what, budget, source, line, element
        As for :func:`check_input_file`.
    stream
        Also accept a pipe or character device (``/dev/stdin``, ``<(...)``): a
        stream the user named on the command line, read (blocking) up to the
        budget.  Folders, block devices and sockets are still refused.

    Raises
    ------
    InputFileError, BudgetError
        As for :func:`check_input_file`.
    """
    location = {"source": source, "line": line, "element": element}
    if stream:
        try:
            mode = os.stat(path).st_mode
        except OSError:
            mode = 0
        stream = stat.S_ISFIFO(mode) or stat.S_ISCHR(mode)
    if not stream:
        check_input_file(path, what, budget=budget, **location)
    cap = limit(budget)
    # O_NONBLOCK: opening a FIFO never waits for a writer (a FIFO without one then reads as empty)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_BINARY", 0)
    try:
        descriptor = os.open(path, flags)
    except OSError as error:
        raise InputFileError(f"{what} cannot be read ({error.strerror or error})", **location) from None
    try:
        mode = os.fstat(descriptor).st_mode
        kind = file_kind(mode)
        if kind is not None and not (stream and (stat.S_ISFIFO(mode) or stat.S_ISCHR(mode))):
            raise InputFileError(f"{what} is {kind}, not a regular file", **location)
        if kind is not None and hasattr(os, "set_blocking"):
            os.set_blocking(descriptor, True)  # a stream: wait for its data (EOF once no writer is left)
        chunks: list[bytes] = []
        total = 0
        while True:
            chunk = os.read(descriptor, min(1 << 20, cap + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > cap:
                budget_of = BUDGETS[budget]
                raise BudgetError(f"reading {what} would need more than {_amount(budget, cap)}, over the "
                                  f"'{budget}' budget (raise it with {budget_of.env}=...)", **location)
    except OSError as error:
        raise InputFileError(f"{what} cannot be read ({error.strerror or error})", **location) from None
    finally:
        os.close(descriptor)
    return b"".join(chunks)
