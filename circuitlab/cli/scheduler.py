"""``--dask-scheduler ADDRESS``: run a command's independent tasks on a dask cluster.

One helper for every command that fans out (``mc``, ``wc``): the option, and
a context manager that connects once to the scheduler and closes the client
when the command ends.  dask is imported only when the option is given, so
``circuitlab --help`` stays fast and dask stays optional
(``pip install circuitlab[distributed]``).
"""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

__all__ = ["add_scheduler_argument", "scheduler_client"]


def add_scheduler_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--dask-scheduler ADDRESS`` to ``parser``.

    Parameters
    ----------
    parser
        The parser of a command whose tasks can run on a dask cluster.

    Examples
    --------
    >>> parser = argparse.ArgumentParser()
    >>> add_scheduler_argument(parser)
    >>> parser.parse_args(["--dask-scheduler", "tcp://10.0.0.2:8786"]).dask_scheduler
    'tcp://10.0.0.2:8786'
    """
    parser.add_argument("--dask-scheduler", metavar="ADDRESS",
                        help="run the tasks on the dask cluster of this scheduler (tcp://HOST:PORT, "
                             "as printed by 'dask scheduler'); results equal a serial run "
                             "(needs circuitlab[distributed])")


@contextmanager
def scheduler_client(args: argparse.Namespace) -> Iterator[Any]:
    """The ``dask.distributed.Client`` of ``--dask-scheduler`` (``None`` without it), closed on exit.

    Parameters
    ----------
    args
        Parsed arguments of a command given :func:`add_scheduler_argument`.

    Yields
    ------
    distributed.Client or None
        Connected once for the whole command.

    Raises
    ------
    circuitlab.parallel.DistributedError
        dask is missing or the scheduler does not answer.

    Examples
    --------
    >>> with scheduler_client(argparse.Namespace(dask_scheduler=None)) as client:
    ...     print(client)
    None
    """
    address = getattr(args, "dask_scheduler", None)
    if address is None:
        yield None
        return
    from circuitlab.parallel import connect

    client = connect(address)
    try:
        yield client
    finally:
        client.close()
