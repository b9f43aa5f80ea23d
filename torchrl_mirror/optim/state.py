r"""Settings from the constructor, state from the checkpoint: loading a torch optimizer.

``torch.optim.Optimizer.load_state_dict`` restores the per-parameter state (moments,
step counts) *and* the saved hyperparameters of every parameter group, so a run resumed
with a new learning rate would silently keep the old one. :func:`load_optimizer_state`
takes the state and keeps the optimizer's own settings, as every update object of this
package does.

Example:
    >>> import torch
    >>> w = torch.nn.Parameter(torch.ones(2))
    >>> old = torch.optim.Adam([w], lr=1e-2)
    >>> w.grad = torch.ones(2); old.step()
    >>> new = torch.optim.Adam([w], lr=1e-4)  # this run's setting
    >>> load_optimizer_state(new, old.state_dict())
    >>> new.param_groups[0]["lr"], int(new.state[w]["step"])
    (0.0001, 1)
"""

from __future__ import annotations

import torch

__all__ = ["load_optimizer_state"]


def load_optimizer_state(optimizer: torch.optim.Optimizer, state_dict: dict) -> None:
    """Load ``state_dict``'s per-parameter state into ``optimizer``, keeping the
    hyperparameters (``lr``, betas, ...) the optimizer was built with, and only those: a
    saved scheduler's ``initial_lr`` is dropped, so a scheduler attached after loading
    starts from this run's rate."""
    settings = [{k: v for k, v in group.items() if k != "params"}
                for group in optimizer.param_groups]
    optimizer.load_state_dict(state_dict)
    for group, kept in zip(optimizer.param_groups, settings, strict=True):
        for key in [key for key in group if key != "params" and key not in kept]:
            del group[key]
        group.update(kept)
