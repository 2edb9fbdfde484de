"""Where independent tasks run: serially, on a concurrent.futures pool, or on a dask cluster.

:func:`task_map` turns ``None``, a :class:`concurrent.futures.Executor`, a
``dask.distributed.Client`` or a scheduler address (``"tcp://HOST:PORT"``)
into an order-preserving ``map(function, iterable)``.  The analyses that fan
out (Monte Carlo chunks, worst-case corners) call it, so the place of the
work never changes a result: every task is a pure function of its arguments
and the results come back in submission order.

dask is optional (``pip install circuitlab[distributed]``) and imported only
when a client or an address is given.  What each task ships: docs/scaling.md.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import CancelledError, Executor
from contextlib import contextmanager
from typing import Any

from circuitlab.errors import CircuitlabError

__all__ = ["DistributedError", "task_map", "connect", "choose", "opened", "CONNECT_TIMEOUT"]

#: seconds to wait for a dask scheduler named by its address
CONNECT_TIMEOUT = 10.0

TaskMap = Callable[[Callable[[Any], Any], Iterable[Any]], Iterator[Any]]


class DistributedError(CircuitlabError):
    """dask is missing, or a scheduler cannot be reached or used."""


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError as error:
        raise DistributedError(
            f"a dask scheduler needs dask.distributed, which is not installed ({error}); "
            "install circuitlab[distributed]") from None
    return distributed


def connect(address: str, *, timeout: float = CONNECT_TIMEOUT) -> Any:
    """A ``dask.distributed.Client`` (the caller closes it) of the scheduler at ``address``.

    Parameters
    ----------
    address, timeout
        ``"tcp://HOST:PORT"`` as printed by ``dask scheduler``; seconds to wait for it (then a
        :class:`DistributedError`, as when dask is missing).
    """
    distributed = _import_distributed()
    address = str(address).strip()
    if "://" not in address and ":" not in address:
        raise DistributedError(f"a dask scheduler address reads tcp://HOST:PORT (got {address!r})")
    try:
        return distributed.Client(address, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as error:
        reason = " ".join(str(error).split()) or type(error).__name__
        raise DistributedError(f"cannot reach the dask scheduler at {address} within {timeout:g} s: "
                               f"{reason}") from None


def _is_dask_object(value: Any) -> bool:
    # by module name: recognizing a Client or KilledWorker must not import dask
    return type(value).__module__.split(".")[0] == "distributed"


def _is_dask_client(target: Any) -> bool:
    return _is_dask_object(target) and hasattr(target, "scatter")


def _call(function: Callable[[Any], Any], argument: Any) -> Any:
    """Run one task on a worker (module level: dask ships it by reference)."""
    return function(argument)


#: what a cluster raises when it cannot run a task (a worker or the scheduler without
#: circuitlab or with another version, a lost connection; KilledWorker and the other
#: exceptions of distributed itself are recognized by their module)
_CLUSTER_FAILURES = (ImportError, RuntimeError, OSError, TimeoutError, CancelledError)


def _cluster_failure(error: BaseException) -> str:
    reason = " ".join(str(error).split()) or type(error).__name__
    if len(reason) > 300:
        reason = reason[:300] + " ..."
    return (f"the dask cluster could not run a task ({type(error).__name__}: {reason}); the scheduler "
            "and every worker need the same circuitlab and numpy as this process")


def _client_map(client: Any) -> TaskMap:
    def mapped(function: Callable[[Any], Any], iterable: Iterable[Any]) -> Iterator[Any]:
        arguments = list(iterable)
        if not arguments:
            return iter(())
        # one copy of the (possibly large) function per worker, not one per task
        shipped = client.scatter(function, broadcast=True, hash=False)
        futures = client.map(_call, [shipped] * len(arguments), arguments, pure=False)
        return _in_order(futures, shipped)

    return mapped


def _in_order(futures: list[Any], shipped: Any) -> Iterator[Any]:
    try:
        for index, future in enumerate(futures):
            try:
                result = future.result()
            except CircuitlabError:
                raise  # a user error raised inside the task: as it would be serially
            except Exception as error:
                if isinstance(error, _CLUSTER_FAILURES) or _is_dask_object(error):
                    raise DistributedError(_cluster_failure(error)) from error
                raise
            yield result
            futures[index] = None  # let the scheduler forget a result already taken
            future.release()
    finally:
        for future in futures:
            if future is not None:
                future.cancel()
        shipped.release()


@contextmanager
def task_map(target: Any = None) -> Iterator[TaskMap]:
    """An order-preserving ``map(function, iterable)`` running on ``target``.

    Parameters
    ----------
    target
        ``None`` (serial, in this process), a :class:`concurrent.futures.Executor`, a
        ``dask.distributed.Client`` or a scheduler address ``"tcp://HOST:PORT"`` (connected here,
        closed on exit); for anything but ``None`` the function and items must be picklable.

    Raises
    ------
    DistributedError
        A target of another type, dask missing for an address, or an unreachable scheduler.

    Examples
    --------
    >>> with task_map(None) as run:
    ...     list(run(abs, [-1, 2, -3]))
    [1, 2, 3]
    """
    with opened(target) as target:
        if target is None:
            yield map
        elif isinstance(target, Executor):
            yield target.map
        else:
            yield _client_map(target)


@contextmanager
def opened(target: Any = None) -> Iterator[Any]:
    """``target`` checked, a scheduler address replaced by a client closed on exit (connect once).

    Parameters
    ----------
    target
        As for :func:`task_map`; :class:`DistributedError` for another type, dask missing for an
        address, or an unreachable scheduler.
    """
    if target is None or isinstance(target, Executor) or _is_dask_client(target):
        yield target
    elif isinstance(target, str):
        client = connect(target)
        try:
            yield client
        finally:
            client.close()
    else:
        raise DistributedError("tasks run on None, a concurrent.futures.Executor, a dask.distributed.Client "
                               f"or a scheduler address 'tcp://HOST:PORT' (got {type(target).__name__})")


def choose(executor: Any = None, client: Any = None) -> Any:
    """The one target of an ``executor=`` / ``client=`` pair (``None`` for neither; both raise).

    Parameters
    ----------
    executor
        A :class:`concurrent.futures.Executor` or ``None``.
    client
        A ``dask.distributed.Client``, a scheduler address or ``None``.

    Examples
    --------
    >>> choose(None, "tcp://127.0.0.1:8786")
    'tcp://127.0.0.1:8786'
    """
    if executor is not None and client is not None:
        raise DistributedError("give executor= or client=, not both")
    return client if client is not None else executor
