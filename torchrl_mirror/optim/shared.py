r"""Optimizer statistics in shared memory, for lock-free asynchronous (Hogwild) training.

A3C (Mnih et al. 2016) shares both the parameters θ and the optimizer's statistics
between workers: with RMSProp, g ← α g + (1 − α) ∇², θ ← θ − lr ∇ / √(g + ε), where g
is one tensor that every worker reads and writes without locks. ``torch.optim`` creates
its state lazily inside the first ``step()``, in the calling process; this module creates
it eagerly and moves it to shared memory, so that an optimizer handed to
``torch.multiprocessing`` workers updates statistics that all of them see.

Example:
    >>> import torch
    >>> model = torch.nn.Linear(3, 1)
    >>> model.share_memory()  # doctest: +ELLIPSIS
    Linear(...)
    >>> optimizer = share_optimizer_state(torch.optim.RMSprop(model.parameters(), lr=1e-3))
    >>> all(t.is_shared() for s in optimizer.state.values() for t in s.values()
    ...     if torch.is_tensor(t))
    True
"""

from __future__ import annotations

import torch

from torchrl_mirror.optim.state import load_optimizer_state

__all__ = ["share_optimizer_state", "load_shared_state_dict", "make_optimizer", "OPTIMIZERS"]

OPTIMIZERS = ("rmsprop", "adam")
"""The shared optimizers :func:`make_optimizer` builds: RMSProp (A3C's) and Adam."""


def share_optimizer_state(optimizer: torch.optim.Optimizer) -> torch.optim.Optimizer:
    """Create ``optimizer``'s per-parameter state now (one step with zero gradients,
    which moves no parameter for RMSProp or Adam) and put every state tensor, the step
    counts included, in shared memory. Returns the optimizer."""
    params = [p for group in optimizer.param_groups for p in group["params"]]
    saved = [p.grad for p in params]
    for p in params:
        p.grad = torch.zeros_like(p)
    before = [p.detach().clone() for p in params]
    optimizer.step()
    for p, b, g in zip(params, before, saved, strict=True):
        if not torch.equal(p.detach(), b):
            raise ValueError(f"{type(optimizer).__name__}: a zero-gradient step moved the "
                             "parameters (weight decay?); cannot initialise its state")
        p.grad = g
    return _share_state_tensors(optimizer)


def _share_state_tensors(optimizer: torch.optim.Optimizer) -> torch.optim.Optimizer:
    for state in optimizer.state.values():
        for key, value in state.items():
            if torch.is_tensor(value):
                state[key] = value.share_memory_()
    return optimizer


def load_shared_state_dict(optimizer: torch.optim.Optimizer, state_dict: dict) -> None:
    """Load the saved per-parameter state (keeping ``optimizer``'s own hyperparameters,
    see :func:`~torchrl_mirror.optim.load_optimizer_state`), which makes new, private
    tensors, then share them."""
    load_optimizer_state(optimizer, state_dict)
    _share_state_tensors(optimizer)


def make_optimizer(name: str, params, lr: float, eps: float = 1e-5,
                   alpha: float = 0.99) -> torch.optim.Optimizer:
    """RMSProp (α, ε as in A3C) or Adam over ``params``, with state in shared memory.

    ``foreach=False`` keeps the state as separate tensors that stay shared."""
    if name == "rmsprop":
        optimizer = torch.optim.RMSprop(params, lr=lr, alpha=alpha, eps=eps, foreach=False)
    elif name == "adam":
        optimizer = torch.optim.Adam(params, lr=lr, eps=eps, foreach=False)
    else:
        raise ValueError(f"optim.name: one of {OPTIMIZERS}, got {name!r}")
    return share_optimizer_state(optimizer)
