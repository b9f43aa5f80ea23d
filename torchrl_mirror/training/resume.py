r"""What a checkpoint needs beyond the networks for a resumed run to be step for step the
run that was never stopped: the random number generators, and the collector's runtime
state (its environments' simulators and the observation it will act on next).

A TorchRL ``Collector`` keeps the tensordict of the current step (observation, running
episode return, done flags) between batches; its ``state_dict()`` holds the transforms'
buffers and counters but not that tensordict nor the simulators ("runtime environment
state is not generally serializable"), so a collector built on resume starts new
episodes. :func:`collector_state` adds both, with
:func:`~torchrl_mirror.envs.snapshot.env_state` for the simulators.

Load order matters: build every object first (building a collector resets its envs and
may draw random numbers), then load the collector's state, then the RNG state last,
right before the first batch.

Example:
    >>> import torch
    >>> from torchrl.collectors import Collector
    >>> from torchrl_mirror.envs import make_env
    >>> def collector():
    ...     return Collector(make_env("CartPole-v1", 2, seed=0), None, frames_per_batch=8,
    ...                      total_frames=-1)
    >>> _ = torch.manual_seed(0)
    >>> first = collector()
    >>> batches = iter(first)
    >>> _ = next(batches)
    >>> saved, rng = collector_state(first), rng_state()
    >>> expected = next(batches)["observation"]
    >>> second = collector()                      # a new process would build it afresh
    >>> load_collector_state(second, saved)
    >>> load_rng_state(rng)
    >>> torch.equal(next(iter(second))["observation"], expected)
    True
"""

from __future__ import annotations

import random
import warnings
from typing import Any

import numpy as np
import torch

from torchrl_mirror.envs.snapshot import env_state, is_restorable, load_env_state

__all__ = ["rng_state", "load_rng_state", "collector_state", "load_collector_state",
           "runtime_state", "load_runtime_state", "saved_runtime"]


def rng_state() -> dict[str, Any]:
    """Every global generator a run draws from: torch's CPU one, each CUDA device's (once
    CUDA is initialised), numpy's and Python's, as plain data (``weights_only`` loads
    it)."""
    name, keys, position, has_gauss, gauss = np.random.get_state()
    state = {"torch": torch.get_rng_state(),
             "numpy": [name, torch.from_numpy(keys.copy()), int(position), int(has_gauss),
                       float(gauss)],
             "python": random.getstate()}
    if torch.cuda.is_available() and torch.cuda.is_initialized():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def load_rng_state(state: dict[str, Any] | torch.Tensor) -> None:
    """Set the generators to ``state`` from :func:`rng_state` (a bare tensor, as older
    checkpoints hold, sets torch's CPU generator only)."""
    if isinstance(state, torch.Tensor):
        torch.set_rng_state(state)
        return
    torch.set_rng_state(state["torch"])
    name, keys, position, has_gauss, gauss = state["numpy"]
    np.random.set_state((name, keys.numpy(), position, has_gauss, gauss))
    random.setstate(state["python"])
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


def _carrier_name(collector) -> str:
    # TorchRL 0.15 calls the step-to-step tensordict _carrier (earlier releases _shuttle)
    for name in ("_carrier", "_shuttle"):
        if hasattr(collector, name):
            return name
    raise TypeError(f"collector_state: {type(collector).__name__} keeps no current step "
                    "(a single-process torchrl Collector does)")


def collector_state(collector) -> dict[str, Any]:
    """A single-process collector's runtime state: its env's simulators and the
    tensordict of the step it will act on next (a copy). A collector with its own
    ``collector_state()`` (:class:`~torchrl_mirror.training.InterleavedCollector`) gives it."""
    if hasattr(collector, "collector_state"):
        return collector.collector_state()
    carrier = getattr(collector, _carrier_name(collector))
    state = {"env": env_state(collector.env),  # the step as nested dicts of CPU tensors
             "carrier": carrier.clone().to("cpu").to_dict(),
             "batch_size": list(carrier.batch_size)}
    if getattr(collector, "track_traj_ids", False):  # the next trajectory id to hand out
        state["traj_pool"] = collector._traj_pool.state_dict()
    return state


def load_collector_state(collector, state: dict[str, Any]) -> None:
    """Put a collector built like the saved one back at the saved step. When the saved
    env state holds no simulators (an ``AtariVectorEnv``, see
    :func:`~torchrl_mirror.envs.is_restorable`), the collector keeps its own
    freshly reset step instead: the emulators start new episodes, so the resume is not
    exact. A collector with its own ``load_collector_state`` loads it."""
    if hasattr(collector, "load_collector_state"):
        collector.load_collector_state(state)
        return
    name = _carrier_name(collector)
    from tensordict import TensorDict

    current = getattr(collector, name)
    saved = TensorDict.from_dict(state["carrier"], batch_size=state["batch_size"])
    missing = set(current.keys(True, True)) - set(saved.keys(True, True))
    if missing or current.batch_size != saved.batch_size:
        raise ValueError(f"load_collector_state: the saved step (batch "
                         f"{tuple(saved.batch_size)}) does not fit this collector's (batch "
                         f"{tuple(current.batch_size)}, keys {sorted(map(str, missing))} "
                         "missing): same env.id and env.num_envs?")
    load_env_state(collector.env, state["env"])
    if not is_restorable(state["env"]):
        warnings.warn("the saved env kept no emulator states (env.backend=ale_vector): the "
                      "resumed run starts new episodes, so it is not an exact resume",
                      stacklevel=2)
        return
    if "traj_pool" in state:
        collector._traj_pool.load_state_dict(state["traj_pool"])
    # each entry on the device the collector keeps it on now (checkpoints load on the CPU)
    if current.device is not None:
        restored = saved.to(current.device)
    else:  # a carrier without a device: each entry where the collector keeps it now
        devices = {key: value.device for key, value in current.items(True, True)}
        restored = saved.clone().clear_device_()
        for key, value in list(restored.items(True, True)):
            restored.set(key, value.to(devices.get(key, value.device)))
    setattr(collector, name, restored)


def runtime_state(*, collector=None, sampler=None, evaluator=None) -> dict[str, Any]:
    """All a run's next batch and evaluation depend on besides the networks and
    optimizers: the collector's (or another ``sampler``'s ``state_dict()``), the
    evaluator's and the RNG state. ``collector=None`` (a Ray collector, whose envs live in
    its workers) leaves the collection out; :func:`load_runtime_state` then says so."""
    state: dict[str, Any] = {}
    if collector is not None:
        state["collector"] = collector_state(collector)
    if sampler is not None:
        state["sampler"] = sampler.state_dict()
    if evaluator is not None:
        state["evaluator"] = evaluator.state_dict()
    state["rng"] = rng_state()  # last: the copies above draw nothing, but stay safe
    return state


def saved_runtime(checkpoint: dict[str, Any]) -> dict[str, Any]:
    """A recipe checkpoint's runtime state; a checkpoint from before it had one holds
    only torch's RNG (``"rng"``), which :func:`load_runtime_state` then loads alone."""
    return checkpoint.get("runtime") or {"rng": checkpoint["rng"]}


def load_runtime_state(state: dict[str, Any], *, collector=None, sampler=None,
                       evaluator=None) -> bool:
    """Load what :func:`runtime_state` saved into objects built like the saved ones, the
    RNG last; call it right before the first batch. Returns whether the collection
    continues exactly (the checkpoint had it and a collector or sampler took it);
    otherwise prints why the environments start new episodes."""
    exact = True
    for name, target, load in (("collector", collector, load_collector_state),
                               ("sampler", sampler, lambda s, st: s.load_state_dict(st))):
        if target is None:
            continue
        if name in state:
            load(target, state[name])
        else:
            exact = False
            print(f"resume: the checkpoint holds no {name} state; the environments start "
                  "new episodes (the run is not step for step the uninterrupted one)")
    if evaluator is not None and "evaluator" in state:
        evaluator.load_state_dict(state["evaluator"])
    load_rng_state(state["rng"])
    return exact
