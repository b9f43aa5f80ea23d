"""Evaluation on separate, separately seeded environments: the deterministic policy (its
mode) by default, or the sampled policy."""

from __future__ import annotations

from collections.abc import Callable

import torch
from tensordict.nn import TensorDictModule
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

__all__ = ["EVAL_POLICIES", "EVAL_SEED_OFFSET", "Evaluator", "episode_returns",
           "evaluate_policy", "evaluation_seed", "exact_average_reward", "make_evaluator"]

EVAL_SEED_OFFSET = 10_000
"""Where evaluation seeds start, far from the training envs' seeds (``seed``,
``seed + 1``, ... for each copy)."""


def evaluation_seed(seed: int, episodes: int) -> int:
    """The seed of a run's first evaluation env: ``10000 + episodes · seed``.

    Copy ``i`` of the evaluation env gets ``evaluation_seed(seed, episodes) + i``, so
    runs with different seeds evaluate on disjoint sets of envs,

        {10000 + episodes·s + i : 0 ≤ i < episodes} ∩ {10000 + episodes·s' + i} = ∅,  s ≠ s',

    and a suite's seeds are separate samples of the evaluation too. (Until 2026-12-21 the
    recipes seeded copy ``i`` with ``seed + 10000 + i``, so seeds s and s + 1 shared
    ``episodes - 1`` of their evaluation envs and failed or passed an evaluation together.)
    Seed 0 is unchanged.

    Example:
        >>> evaluation_seed(0, 10), evaluation_seed(3, 10)
        (10000, 10030)
    """
    if episodes < 1:
        raise ValueError(f"eval.episodes must be at least 1, got {episodes}")
    return EVAL_SEED_OFFSET + episodes * seed

EVAL_POLICIES = {"mode": ExplorationType.DETERMINISTIC, "sample": ExplorationType.RANDOM}
"""``eval.policy`` settings: ``"mode"``, the deterministic action (the protocol), or
``"sample"``, a draw from π."""


@torch.no_grad()
def evaluate_policy(actor: TensorDictModule, env: EnvBase, max_steps: int,
                    policy: str = "mode") -> float:
    """Mean return of the first episode of each copy of the batched ``env`` under the
    actor's deterministic action (``policy="mode"``) or a sampled one (``"sample"``), at
    most ``max_steps`` steps each: the mean of :func:`episode_returns`."""
    return episode_returns(actor, env, max_steps, policy).mean().item()


@torch.no_grad()
def episode_returns(actor: TensorDictModule, env: EnvBase, max_steps: int,
                    policy: str = "mode") -> torch.Tensor:
    """The return of the first episode of each copy of the batched ``env`` (float64, one
    per copy, on the CPU), under ``policy`` (``"mode"`` or ``"sample"``), at most
    ``max_steps`` steps. The running sums live on the env's device, beside its rewards.

    Steps one transition at a time and keeps nothing but the running returns, so memory
    stays flat however long the episodes (a pixel rollout of 10,000 steps would hold
    gigabytes). An episode still running at ``max_steps`` counts with its return so far.

    Each copy plays its env's **next start** once per call, as the benchmark protocol's
    peers do: a copy whose episode ends is reset by the env (and its later episode
    ignored), but its start-state RNG (gymnasium's ``np_random``) is put back afterwards
    to where it was when that episode ended, so the next call's reset draws the start
    right after this one's. Without that, a copy would skip one start per ended episode
    and the starts a call plays would depend on how long the episodes were. (Envs whose
    copies are not gymnasium envs in one process, e.g. ale-py's ``AtariVectorEnv``, go on
    from where they are.)
    """
    if policy not in EVAL_POLICIES:
        raise ValueError(f"eval.policy must be one of {sorted(EVAL_POLICIES)}, got {policy!r}")
    n = env.batch_size.numel() if env.batch_size else 1
    device = env.device if env.device is not None else torch.device("cpu")
    returns = torch.zeros(n, dtype=torch.float64, device=device)  # beside the rewards
    finished = torch.zeros(n, dtype=torch.bool, device=device)
    rngs = _start_generators(env)
    if rngs is not None and len(rngs) != n:
        rngs = None
    at_end: list[dict | None] = [None] * n  # each copy's RNG state when its episode ended
    with set_exploration_type(EVAL_POLICIES[policy]):
        td = env.reset()
        for _ in range(max_steps):
            before = ([None if ended else rng.bit_generator.state
                       for rng, ended in zip(rngs, finished.tolist(), strict=True)]
                      if rngs is not None else None)
            # finished copies are reset by the env and their later episodes ignored
            step, td = env.step_and_maybe_reset(actor(td))
            reward = step["next", "reward"].reshape(n).double()
            returns += torch.where(finished, torch.zeros_like(reward), reward)
            done = step["next", "done"].reshape(n)
            if before is not None:
                for i in torch.nonzero(done & ~finished).flatten().tolist():
                    at_end[i] = before[i]  # a step draws no start, its reset does
            finished |= done
            if finished.all():
                break
    if rngs is not None:  # undo the resets of ended episodes: the next call's starts
        for rng, state in zip(rngs, at_end, strict=True):
            if state is not None:
                rng.bit_generator.state = state
    return returns.cpu()


def _start_generators(env: EnvBase) -> list | None:
    """The start-state RNGs (``np_random``) of ``env``'s copies, one per copy in batch
    order, when it wraps gymnasium envs stepped in this process (a ``SyncVectorEnv``
    under TorchRL's ``GymWrapper``, transforms aside); otherwise ``None``."""
    import gymnasium as gym
    from torchrl.envs import GymWrapper, TransformedEnv

    while isinstance(env, TransformedEnv):
        env = env.base_env
    inner = getattr(env, "_env", None) if isinstance(env, GymWrapper) else None
    if not isinstance(inner, gym.vector.SyncVectorEnv):
        return None
    return [copy_.unwrapped.np_random for copy_ in inner.envs]


@torch.no_grad()
def exact_average_reward(actor: TensorDictModule, mdp) -> float:
    """ρ(π) of the actor's softmax policy on a known finite MDP with one-hot observations:
    the exact value a sampled evaluation would estimate."""
    from tensordict import TensorDict

    device = next(actor.parameters()).device
    eye = torch.eye(mdp.n_states, device=device)
    logits = actor.module[0](TensorDict({"observation": eye}, [mdp.n_states], device=device))
    return mdp.evaluate(torch.softmax(logits["logits"].double().cpu(), -1)).rho.item()


class Evaluator:
    """A run's evaluation: ``evaluator()`` is the current policy's mean return (or exact
    ρ(π)). Its environments are seeded once and then continue from one evaluation to the
    next (each starts new episodes from where the last left the envs' RNG), so their
    state is part of a run: ``state_dict()`` / ``load_state_dict()`` carry it
    (:func:`~torchrl_mirror.envs.snapshot.env_state`), for exact resumes.

    Args:
        evaluate: returns the mean return of the current policy.
        env: the evaluation env ``evaluate`` steps, if any.
    """

    def __init__(self, evaluate: Callable[[], float], env: EnvBase | None = None) -> None:
        self._evaluate, self.env = evaluate, env

    def __call__(self) -> float:
        return self._evaluate()

    def state_dict(self) -> dict:
        from torchrl_mirror.envs.snapshot import env_state

        return {} if self.env is None else {"env": env_state(self.env)}

    def load_state_dict(self, state: dict) -> None:
        from torchrl_mirror.envs.snapshot import load_env_state

        if self.env is not None and "env" in state:
            load_env_state(self.env, state["env"])


def make_evaluator(actor: TensorDictModule, env_id: str, episodes: int, max_steps: int,
                   seed: int, device="cpu", policy: str = "mode", **env_options) -> Evaluator:
    """The recipes' evaluation: on ``finite/...`` ids the exact average reward ρ(π);
    otherwise the mean return of the deterministic (``policy="mode"``, the protocol's) or
    sampled (``"sample"``) policy over ``episodes`` separate envs, copy ``i`` seeded
    ``seed + i`` (the recipes pass :func:`evaluation_seed`). ``env_options`` go to
    ``make_env`` (``grayscale=`` for ALE ids: evaluate on the frames the policy trained on)."""
    from torchrl_mirror.envs import is_finite, make_env, parse_finite_id

    if is_finite(env_id):
        mdp = parse_finite_id(env_id)
        return Evaluator(lambda: exact_average_reward(actor, mdp))
    eval_env = make_env(env_id, episodes, seed=seed, device=device, **env_options)
    return Evaluator(lambda: evaluate_policy(actor, eval_env, max_steps, policy), eval_env)
