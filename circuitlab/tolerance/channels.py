"""Monte Carlo of a hierarchical design channel by channel, and the yield of the whole board.

The channels of a board (:func:`circuitlab.design.channels.channels`: the 16
taxel channels of ``designs/slip_board_16``) meet only at ground and the
supplies, and their parts are toleranced independently, so the board's
Monte Carlo is one run per channel on that channel alone (a matrix 1/N the
size, no N-fold parameter vector).  Sample ``i`` of the board is sample ``i``
of every channel: the board passes when every channel passes, which is an
exact joint sample because the channels' draws are independent (each
channel has its own random stream, :func:`channel_seed`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from circuitlab.tolerance.results_board import BoardYield

__all__ = ["BoardYield", "board_yield", "channel_seed", "has_channels", "channel_tolerances", "single_channel"]


def channel_seed(seed: int, index: int) -> int:
    """The seed of channel ``index``'s random stream, derived from the run's ``seed``.

    Parameters
    ----------
    seed
        The run's seed.
    index
        Channel position, from 0.

    Examples
    --------
    >>> channel_seed(1, 0) == channel_seed(1, 0) != channel_seed(1, 1)  # SeedSequence([seed, index]), 63 bits
    True
    """
    return int(np.random.SeedSequence([int(seed), int(index)]).generate_state(2, np.uint64)[0] >> np.uint64(1))


def board_yield(channels: Sequence[str], results: Sequence[Any],
                limits: Sequence[tuple[float | None, float | None]]) -> BoardYield:
    """Combine per-channel Monte Carlo results into the board's yield.

    Parameters
    ----------
    channels, results, limits
        Channel names in order, their results (scalar metric, one ``n``) and ``(lower, upper)`` each.
    """
    from circuitlab.errors import AnalysisError

    sizes = {int(r.n) for r in results}
    if len(sizes) != 1:
        raise AnalysisError(f"channels ran different sample counts {sorted(sizes)}")
    passing = np.array([~r.failing(lower=low, upper=high) for r, (low, high) in zip(results, limits)], dtype=bool)
    return BoardYield(tuple(channels), tuple(results), tuple(tuple(lim) for lim in limits), passing)


def has_channels(design: Any) -> bool:
    """Whether ``design`` repeats a channel subcircuit with an output (:func:`circuitlab.design.channels.channels`).

    Parameters
    ----------
    design
        A loaded design.

    Examples
    --------
    >>> from circuitlab.design import load_design
    >>> has_channels(load_design("designs/slip_board_16")), has_channels(load_design("designs/slip_stage"))
    (True, False)
    """
    from circuitlab.design.channels import channels

    return any(c.output is not None for c in channels(design))


def channel_tolerances(single: Any, extra: Any, instance: str) -> Any:
    """The tolerances of one channel alone: its ``[tolerances]`` plus the ``extra`` entries that name its parts.

    Parameters
    ----------
    single
        The channel alone (:func:`circuitlab.design.channels.channel_design`).
    extra
        Extra entries (a :class:`~circuitlab.tolerance.sampling.ToleranceSet`); one naming only other
        channels' parts (``X3.R2`` on channel X5) is left out.
    instance
        The channel's instance, for the error message.
    """
    from dataclasses import replace

    from circuitlab.errors import CircuitlabError
    from circuitlab.tolerance.designs import design_tolerances
    from circuitlab.tolerance.sampling import ToleranceSet

    own = []
    for item in extra.items:
        try:
            ToleranceSet((item,)).resolve(single.circuit)
        except CircuitlabError:
            continue  # names a part of another channel
        own.append(item)
    entries = replace(extra, items=tuple(own))
    covered = frozenset(p.upper() for p in entries.resolve(single.circuit).paths) if own else frozenset()
    tolerances = design_tolerances(single, skip=covered) + entries
    if not tolerances.items:
        raise CircuitlabError(f"no tolerances on channel {instance}: give --tol or [tolerances]")
    return tolerances


def single_channel(design: Any, node: str, extra: Any) -> tuple[Any, Any] | None:
    """``(channel design, its tolerances)`` of the channel of ``design`` holding ``node``, else None.

    Parameters
    ----------
    design, node, extra
        A hierarchical design (settings applied), the output node, extra entries (:func:`channel_tolerances`).
    """
    from circuitlab.design.channels import channel_design, channel_of_node

    channel = channel_of_node(design, node)
    if channel is None:
        return None
    single = channel_design(design, channel)
    return single, channel_tolerances(single, extra, channel.instance)
