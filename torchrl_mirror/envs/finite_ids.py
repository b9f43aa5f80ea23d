r"""Names for known finite MDPs, so recipes can take them as ``env.id``.

``finite/RiverSwim-<n>`` is :meth:`FiniteMDP.river_swim(n) <FiniteMDP.river_swim>`;
``finite/Garnet-<X>-<A>-<branching>-s<seed>`` is :meth:`FiniteMDP.garnet`.

Example:
    >>> parse_finite_id("finite/Garnet-10-3-2-s0").n_states
    10
    >>> parse_finite_id("finite/RiverSwim-6").n_actions
    2
"""

from __future__ import annotations

import re

from torchrl_mirror.exact.mdp import FiniteMDP

__all__ = ["is_finite", "parse_finite_id"]

_RIVER_SWIM = re.compile(r"finite/RiverSwim-(\d+)")
_GARNET = re.compile(r"finite/Garnet-(\d+)-(\d+)-(\d+)-s(\d+)")


def is_finite(env_id: str) -> bool:
    """Whether ``env_id`` names a known finite MDP (``finite/...``)."""
    return env_id.startswith("finite/")


def parse_finite_id(env_id: str) -> FiniteMDP:
    """The FiniteMDP named by ``env_id``; an unknown name raises ``ValueError``."""
    if match := _RIVER_SWIM.fullmatch(env_id):
        return FiniteMDP.river_swim(int(match[1]))
    if match := _GARNET.fullmatch(env_id):
        X, A, branching, seed = (int(g) for g in match.groups())
        return FiniteMDP.garnet(X, A, branching=branching, seed=seed)
    raise ValueError(
        f"env.id: unknown finite MDP {env_id!r}; use finite/RiverSwim-<n> or "
        "finite/Garnet-<states>-<actions>-<branching>-s<seed>"
    )
