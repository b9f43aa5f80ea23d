r"""The runtime state of an environment: what the next step of each copy depends on, so
that a checkpoint can carry it and a resumed run continue the same episodes with the same
random numbers. The state is plain data (tensors, numbers, strings, lists, dicts), so
``torch.load(..., weights_only=True)`` reads it back.

TorchRL's ``env.state_dict()`` holds the transforms' buffers, not the simulator (its
collectors say so: "runtime environment state is not generally serializable"). These
functions take the simulator too, for the envs the recipes build:

- a ``TransformedEnv``: its base env's state and the transforms' ``state_dict()``;
- a ``GymWrapper`` over a gymnasium ``SyncVectorEnv`` or a single gymnasium env: for each
  copy, every wrapper layer's attributes (a classic-control env's physical state and its
  ``np_random``, ``TimeLimit``'s step count, ...; spaces, specs and enums are settings
  and stay out; an attribute of another type raises ``TypeError`` naming it) and, for
  ALE games, the emulator's
  ``cloneState(include_rng=True)`` (the RAM, the frame counters, the sticky-action RNG)
  plus the last action that sticky actions repeat, which ALE's state leaves out (found
  by trial, see ``_sticky_action``); for MinAtar games, the game's attributes, its
  RandomState and the last action its sticky actions repeat; the vector env's last
  observations and flags;
- a :class:`~torchrl_mirror.envs.FiniteMDPEnv`: its generator (its state lives in the
  tensordict the collector carries);
- an :class:`~torchrl_mirror.envs.ale_vector.AleVectorEnv` (ale-py's ``AtariVectorEnv``,
  ``backend="ale_vector"``), or a ``GymWrapper`` over an ``AtariVectorEnv``: nothing
  can be saved (its C++ interface has no state to clone), so the state says so
  (``{"restorable": False, ...}``, :func:`is_restorable`), loading it changes nothing, and
  a resumed collector starts new episodes (:func:`~torchrl_mirror.training.resume.
  load_collector_state`).

Another env class raises ``TypeError`` naming it; register a pair of functions for it with
``env_state.register(MyEnv)`` and ``load_env_state.register(MyEnv)``
(:func:`functools.singledispatch`).

Example:
    >>> import torch
    >>> from torchrl_mirror.envs import make_env
    >>> env = make_env("CartPole-v1", num_envs=2, seed=0)
    >>> start = env.reset()
    >>> saved = env_state(env)                   # the simulators at this moment
    >>> def steps():                             # 100 random steps, resets included
    ...     torch.manual_seed(0)
    ...     return env.rollout(100, auto_reset=False, tensordict=start.clone(),
    ...                        break_when_any_done=False)["next", "observation"]
    >>> first = steps()
    >>> load_env_state(env, saved)               # back to that moment
    >>> torch.equal(steps(), first)
    True
"""

from __future__ import annotations

from functools import singledispatch
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from torchrl.envs import EnvBase, GymWrapper, TransformedEnv

from torchrl_mirror.envs.ale_vector import NOT_RESTORABLE, AleVectorEnv
from torchrl_mirror.envs.finite_mdp import FiniteMDPEnv

__all__ = ["env_state", "load_env_state", "gym_env_state", "load_gym_env_state"]

# gymnasium SyncVectorEnv attributes that change with each step (the rest are settings,
# the sub-envs and their constructors, which are not picklable)
_VECTOR_RUNTIME = ("_env_obs", "_observations", "_rewards", "_terminations", "_truncations",
                   "_autoreset_envs")


def _layers(env: gym.Env) -> list[gym.Env]:
    """The wrapper chain from the outermost wrapper to the unwrapped env."""
    layers = [env]
    while isinstance(layers[-1], gym.Wrapper):
        layers.append(layers[-1].env)
    return layers


class _SettingNotStateError(Exception):
    """Raised inside :func:`_encode` for a value that is part of the env's construction."""


def _is_setting(value) -> bool:
    from enum import Enum

    from gymnasium.envs.registration import EnvSpec

    return (isinstance(value, gym.Space | EnvSpec | Enum | gym.Env)
            or type(value).__name__ in ("ALEInterface",)
            or _is_minatar_game(value))  # saved on its own, by _minatar_state


def _is_minatar_game(value) -> bool:
    """Whether ``value`` is a MinAtar ``Environment`` (the ``game`` of its gymnasium env)."""
    return type(value).__module__ == "minatar.environment"


def _minatar_state(game) -> dict[str, Any]:
    """A MinAtar game's runtime state: the attributes of its wrapper (its RandomState,
    the last action sticky actions repeat) and of the game itself (ball, paddle, bricks,
    ...); once seeded, the two share one RandomState, and a load keeps it shared."""
    return {"wrapper": {name: _encode(value, f"minatar.{name}")
                        for name, value in vars(game).items() if name != "env"},
            "game": {name: _encode(value, f"minatar.env.{name}")
                     for name, value in vars(game.env).items()},
            "shared_random": game.env.random is game.random}


def _load_minatar_state(game, state: dict[str, Any]) -> None:
    vars(game).update(_decode(state["wrapper"]))
    vars(game.env).update(_decode(state["game"]))
    if state["shared_random"]:
        game.env.random = game.random


def _encode(value, where: str):
    """``value`` as plain data that ``torch.load(weights_only=True)`` reads back: tensors,
    numbers, strings, lists and dicts. Spaces, specs, enums and inner envs are settings
    (raise ``_SettingNotStateError``); an unknown object raises ``TypeError`` naming ``where``."""
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, np.ndarray):
        if value.dtype == object:
            raise TypeError(f"env_state: {where} is an array of Python objects")
        return {"__ndarray__": torch.from_numpy(np.array(value, copy=True))}
    if isinstance(value, np.generic):
        return {"__npscalar__": torch.from_numpy(np.array(value)), "dtype": str(value.dtype)}
    if isinstance(value, np.random.Generator):
        return {"__generator__": _encode(value.bit_generator.state, where)}
    if isinstance(value, np.random.RandomState):
        return {"__randomstate__": _encode(value.get_state(legacy=False), where)}
    if isinstance(value, list | tuple):
        items = [_encode(item, f"{where}[{i}]") for i, item in enumerate(value)]
        return items if isinstance(value, list) else {"__tuple__": items}
    if isinstance(value, dict) and all(isinstance(key, str) for key in value):
        return {key: _encode(item, f"{where}.{key}") for key, item in value.items()}
    if _is_setting(value):
        raise _SettingNotStateError
    raise TypeError(f"env_state: cannot save {where} ({type(value).__name__}); register an "
                    "env_state function for this env")


def _decode(value):
    if isinstance(value, list):
        return [_decode(item) for item in value]
    if not isinstance(value, dict):
        return value
    if "__ndarray__" in value:
        return value["__ndarray__"].numpy().copy()
    if "__npscalar__" in value:
        return value["__npscalar__"].numpy().astype(value["dtype"])[()]
    if "__generator__" in value:
        state = _decode(value["__generator__"])
        generator = np.random.Generator(getattr(np.random, state["bit_generator"])())
        generator.bit_generator.state = state
        return generator
    if "__randomstate__" in value:
        random_state = np.random.RandomState()
        random_state.set_state(_decode(value["__randomstate__"]))
        return random_state
    if "__tuple__" in value:
        return tuple(_decode(item) for item in value["__tuple__"])
    return {key: _decode(item) for key, item in value.items()}


def _attributes(layer: gym.Env) -> dict[str, Any]:
    """The layer's attributes that change as it runs, as plain data (settings left out)."""
    out = {}
    for name, value in vars(layer).items():
        try:
            out[name] = _encode(value, f"{type(layer).__name__}.{name}")
        except _SettingNotStateError:
            continue
    return out


_PROBE_FRAMES = 16  # a sticky run this long has probability 0.25**16 ≈ 2e-10
_FORCE_FRAMES = 64  # ... and one of 64 frames with no fresh action, 0.25**64


def _force_sticky_action(ale, action) -> None:
    """Make ``action`` the emulator's last action (ALE's private ``m_player_a_action``):
    act it for 64 frames, so it has been taken afresh at least once (every sticky frame
    keeps the last action). The caller restores the emulator state afterwards."""
    for _ in range(_FORCE_FRAMES):
        ale.act(action)


def _sticky_action(ale, saved) -> int | None:
    """ALE's last action, which ``cloneState`` leaves out (ale-py 0.12.1 serializes the
    machine and its RNG, not ``m_player_a_action``, and has no getter), found by trial:
    from ``saved`` the true last action and each candidate are run for 16 frames of
    NOOP; a candidate whose every frame matches the truth's (the whole serialized
    machine) acts like it in any future, since a sticky frame repeats the last action
    whatever is submitted and the first fresh frame ends its influence. The emulator is
    left as it was: ``saved``, with the found action as its last. ``None`` without sticky
    actions."""
    if ale.getFloat("repeat_action_probability") == 0:
        return None
    actions = list(ale.getMinimalActionSet())
    noop = actions[0]

    def probe() -> list[bytes]:
        frames = []
        for _ in range(_PROBE_FRAMES):
            ale.act(noop)
            frames.append(ale.cloneState(include_rng=True).serialize())
        return frames

    truth = probe()  # the live emulator, with its true last action
    found = None
    for candidate in actions:
        _force_sticky_action(ale, candidate)
        ale.restoreState(saved)
        if probe() == truth:
            found = candidate
            break
    if found is None:  # cannot happen: the true last action is one of the minimal set
        raise RuntimeError("env_state: no action reproduces the emulator's next frames")
    _force_sticky_action(ale, found)
    ale.restoreState(saved)
    return found.value


def gym_env_state(env: gym.Env) -> list[dict[str, Any]]:
    """One gymnasium env's runtime state: every layer's attributes (the inner env aside)
    and, for ALE, the emulator state with its RNG."""
    state = []
    for layer in _layers(env):
        ale = getattr(layer, "ale", None) if not isinstance(layer, gym.Wrapper) else None
        entry = {"attributes": _attributes(layer)}
        game = vars(layer).get("game")
        if _is_minatar_game(game):
            entry["minatar"] = _minatar_state(game)
        if ale is not None:
            saved = ale.cloneState(include_rng=True)
            entry["sticky_action"] = _sticky_action(ale, saved)
            entry["ale"] = torch.frombuffer(bytearray(saved.serialize()), dtype=torch.uint8)
        state.append(entry)
    return state


def load_gym_env_state(env: gym.Env, state: list[dict[str, Any]]) -> None:
    """Put ``env`` (built like the one saved: same id, same wrappers) in ``state``."""
    layers = _layers(env)
    if len(layers) != len(state):
        raise ValueError(f"load_env_state: the saved env had {len(state)} wrapper layers, "
                         f"this one has {len(layers)} ({[type(x).__name__ for x in layers]})")
    for layer, entry in zip(layers, state, strict=True):
        vars(layer).update(_decode(entry["attributes"]))
        if "minatar" in entry:
            _load_minatar_state(layer.game, entry["minatar"])
        if "ale" in entry:
            import ale_py

            if entry.get("sticky_action") is not None:
                _force_sticky_action(layer.ale, ale_py.Action(entry["sticky_action"]))
            layer.ale.restoreState(ale_py.ALEState(entry["ale"].numpy().tobytes()))


def is_restorable(state: dict[str, Any]) -> bool:
    """Whether an :func:`env_state` holds the simulators (``False`` for an
    ``AtariVectorEnv``, at any depth of transforms)."""
    while isinstance(state, dict):
        if state.get("restorable") is False:
            return False
        state = state.get("base_env")
    return True


@singledispatch
def env_state(env: EnvBase) -> dict[str, Any]:
    """The runtime state of a TorchRL ``env`` (see the module docstring for which envs)."""
    raise TypeError(f"env_state: no runtime state for {type(env).__name__}; supported: "
                    "TransformedEnv, GymWrapper (gymnasium env or SyncVectorEnv), "
                    "FiniteMDPEnv, or register one with env_state.register")


@singledispatch
def load_env_state(env: EnvBase, state: dict[str, Any]) -> None:
    """Put ``env`` back in a state returned by :func:`env_state` on an env built the same
    way."""
    raise TypeError(f"load_env_state: no runtime state for {type(env).__name__}")


@env_state.register
def _(env: TransformedEnv) -> dict[str, Any]:
    return {"base_env": env_state(env.base_env),
            "transform": {key: value.detach().clone()
                          for key, value in env.transform.state_dict().items()}}


@load_env_state.register
def _(env: TransformedEnv, state: dict[str, Any]) -> None:
    load_env_state(env.base_env, state["base_env"])
    env.transform.load_state_dict(state["transform"])


@env_state.register
def _(env: GymWrapper) -> dict[str, Any]:
    inner = env._env  # TorchRL keeps the wrapped gymnasium env here (torchrl 0.15)
    if isinstance(inner, gym.vector.SyncVectorEnv):
        return {"copies": [gym_env_state(copy_) for copy_ in inner.envs],
                "vector": {name: _encode(getattr(inner, name), f"SyncVectorEnv.{name}")
                           for name in _VECTOR_RUNTIME if hasattr(inner, name)}}
    if type(inner).__name__ == "AtariVectorEnv":
        return {"restorable": False, "why": NOT_RESTORABLE}
    if isinstance(inner, gym.vector.VectorEnv):
        raise TypeError(f"env_state: {type(inner).__name__} keeps its copies in other "
                        "processes; build the env with make_env (a SyncVectorEnv)")
    return {"copies": [gym_env_state(inner)]}


@load_env_state.register
def _(env: GymWrapper, state: dict[str, Any]) -> None:
    if state.get("restorable") is False:
        return  # an AtariVectorEnv: its emulators go on from where they are
    inner = env._env
    copies = inner.envs if isinstance(inner, gym.vector.SyncVectorEnv) else [inner]
    if len(copies) != len(state["copies"]):
        raise ValueError(f"load_env_state: the saved env had {len(state['copies'])} copies, "
                         f"this one has {len(copies)} (env.num_envs must match)")
    for copy_, saved in zip(copies, state["copies"], strict=True):
        load_gym_env_state(copy_, saved)
    for name, value in state.get("vector", {}).items():
        setattr(inner, name, _decode(value))


@env_state.register
def _(env: AleVectorEnv) -> dict[str, Any]:
    return {"restorable": False, "why": NOT_RESTORABLE}


@load_env_state.register
def _(env: AleVectorEnv, state: dict[str, Any]) -> None:
    return  # its emulators go on from where they are


@env_state.register
def _(env: FiniteMDPEnv) -> dict[str, Any]:
    return {"generator": env._generator.get_state().clone()}


@load_env_state.register
def _(env: FiniteMDPEnv, state: dict[str, Any]) -> None:
    env._generator.set_state(state["generator"])
