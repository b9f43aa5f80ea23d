r"""TRPO's vine sampling (Schulman et al. 2015, §5.2): a rollout set of states, every action
tried from each, short rollouts from restored simulator states with common random numbers.

1. **Trunk.** The policy runs for ``n_states · stride`` steps; every ``stride``-th state
   joins the rollout set, with a snapshot of the simulator (ALE ``cloneState`` with its
   RNG, restored into one emulator per branch; a deep copy of a classic-control env).
   ALE frames pass through the report's pipeline (``make_env``'s, from
   :mod:`torchrl_mirror.envs.atari`, with the same ``grayscale`` mode) before the policy
   sees them.
2. **Branches.** From each snapshot, every action a is taken once, then the policy for
   ``rollout_length − 1`` more steps. All branches of one state share their random numbers
   (the same generator seed for the policy, the same simulator RNG state), so the
   differences between Q̂(s, a) come from the actions, not from noise.
3. **Advantages.** Q̂(s, a) = Σ_t γ^t r_t along the branch (cut at termination);
   Â(s, a) = Q̂(s, a) − Σ_b π(b|s) Q̂(s, b). The batch carries them for every action as
   ``advantage_per_action``, so :class:`~torchrl_mirror.objectives.SurrogateLoss` uses
   the all-actions estimator Σ_a π_θ(a|s) Â(s, a) with no importance weights.

Branches of all states are stepped in lockstep, one batched policy call per step.
No peer library (sb3-contrib, Tianshou, baselines) implements the vine.

Example:
    >>> import torch
    >>> from torchrl.data import OneHot
    >>> from torchrl_mirror.models import make_actor
    >>> actor = make_actor(4, OneHot(2))
    >>> vine = VineSampler("CartPole-v1", actor, n_states=8, rollout_length=10, seed=0)
    >>> batch = vine.sample()
    >>> tuple(batch["advantage_per_action"].shape), vine.frames_per_sample
    ((8, 2), 192)
"""

from __future__ import annotations

import copy

import gymnasium as gym
import numpy as np
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torchrl.envs import Compose
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_mirror.envs.atari import (
    V5_FRAME_SKIP,
    V5_STICKY_ACTIONS,
    atari_make_kwargs,
    atari_transforms,
    check_grayscale,
)
from torchrl_mirror.envs.gym import check_env_id, is_atari
from torchrl_mirror.envs.snapshot import gym_env_state, load_gym_env_state

__all__ = ["VineSampler"]


class _Snapshot:
    """A restorable copy of one gymnasium env's simulator state."""

    def __init__(self, env: gym.Env) -> None:
        ale = getattr(env.unwrapped, "ale", None)
        if ale is not None:
            self.kind, self.state = "ale", ale.cloneState(include_rng=True)
            self.env = env
        else:
            self.kind, self.state = "copy", copy.deepcopy(env)

    def restore(self, into: gym.Env | None = None) -> gym.Env:
        """The simulator in the saved state: ``into`` (another env of the same ALE game,
        so that branches run side by side) or the original env for ALE; a fresh deep
        copy for classic control."""
        if self.kind == "ale":
            target = into if into is not None else self.env
            target.unwrapped.ale.restoreState(self.state)
            return target
        return copy.deepcopy(self.state)


class VineSampler:
    """Vine batches for TRPO on a gymnasium env with discrete actions.

    Args:
        env_id: a gymnasium id (classic control or ``ALE/...``).
        actor: the policy (a TorchRL ProbabilisticActor with a categorical output).
        n_states: size of the rollout set per batch.
        rollout_length: steps per branch, the first being the tried action.
        stride: trunk steps between two rollout-set states.
        gamma: discount of the branch returns.
        seed: seed of the trunk env and of the common random numbers.
        grayscale: ALE ids: ``"emulator"`` or ``"transform"``, as ``make_env``'s (see
            :mod:`torchrl_mirror.envs.atari`); ignored by other envs.
        image_size: ALE ids: side of the square frame (64).
        device: where the actor runs and the batch is returned (the simulators and the
            common random numbers stay on the CPU).
        **make_kwargs: passed to ``gym.make`` (for ALE, over v5's frame skip 4 and
            sticky actions 0.25).
    """

    def __init__(
        self,
        env_id: str,
        actor: TensorDictModule,
        n_states: int = 64,
        rollout_length: int = 20,
        stride: int = 4,
        gamma: float = 0.99,
        seed: int = 0,
        grayscale: str = "emulator",
        image_size: int = 64,
        device: torch.device | str = "cpu",
        **make_kwargs,
    ) -> None:
        check_env_id(env_id)
        check_grayscale(grayscale)
        for name, value in (("n_states", n_states), ("rollout_length", rollout_length),
                            ("stride", stride)):
            if not (isinstance(value, int) and value >= 1):
                raise ValueError(f"vine.{name} must be an integer ≥ 1, got {value!r}")
        self.env_id, self.actor = env_id, actor
        self.n_states, self.rollout_length, self.stride = n_states, rollout_length, stride
        self.gamma, self.seed = float(gamma), int(seed)
        self.device = torch.device(device)
        self.atari = is_atari(env_id)
        if self.atari:  # make_env's defaults: v5's frame skip and sticky actions
            make_kwargs = {**atari_make_kwargs(V5_FRAME_SKIP, V5_STICKY_ACTIONS, grayscale),
                           **make_kwargs}
            self._pipeline = Compose(*atari_transforms(image_size, grayscale))
        self._make_kwargs = make_kwargs
        self._trunk = gym.make(env_id, **make_kwargs)
        if not isinstance(self._trunk.action_space, gym.spaces.Discrete):
            raise ValueError(f"VineSampler: {env_id} has no discrete action space")
        self.n_actions = int(self._trunk.action_space.n)
        self._branch_envs: list[gym.Env] = []  # ALE: one emulator per branch, reused
        raw, _ = self._trunk.reset(seed=seed)
        self._obs = self._observe(raw[None])[0]
        self._calls = 0
        self.last_frames = 0

    @property
    def frames_per_sample(self) -> int:
        """At most this many env steps per :meth:`sample` (trunk plus all branches; a
        branch that terminates early takes fewer, see ``last_frames``)."""
        return self.n_states * (self.stride + self.n_actions * self.rollout_length)

    def _observe(self, raw: np.ndarray) -> np.ndarray:
        """Observations as the policy sees them: float32, and for ALE the report's 64×64
        pipeline applied to the raw frames ([B, 210, 160] or [B, 210, 160, 3])."""
        if not self.atari:
            return np.asarray(raw, dtype=np.float32)
        td = TensorDict({"observation": torch.as_tensor(np.asarray(raw))}, [len(raw)])
        return self._pipeline(td)["observation"].numpy()

    def state_dict(self) -> dict:
        """The sampler's runtime state, for exact resumes: the trunk simulator and its
        observation, the call count (it seeds the common random numbers) and, for ALE,
        the branch emulators (the last action that sticky actions repeat survives a
        ``restoreState``). Settings stay the constructor's."""
        return {"trunk": gym_env_state(self._trunk), "obs": torch.from_numpy(self._obs.copy()),
                "calls": self._calls, "last_frames": self.last_frames,
                "branches": [gym_env_state(env) for env in self._branch_envs]}

    def load_state_dict(self, state: dict) -> None:
        """Continue from a :meth:`state_dict` of a sampler built with the same settings."""
        load_gym_env_state(self._trunk, state["trunk"])
        self._obs, self._calls = state["obs"].numpy().copy(), int(state["calls"])
        self.last_frames = int(state["last_frames"])
        self._make_branch_envs(len(state["branches"]))
        for env, saved in zip(self._branch_envs, state["branches"], strict=False):
            load_gym_env_state(env, saved)

    def _make_branch_envs(self, count: int) -> None:
        """ALE: emulators for the branches, made once and reused."""
        while len(self._branch_envs) < count:
            env = gym.make(self.env_id, **self._make_kwargs)
            env.reset(seed=self.seed + len(self._branch_envs) + 1)
            self._branch_envs.append(env)

    def _branches(self, snapshots: list[_Snapshot]) -> list[gym.Env]:
        """N·A simulators, each branch of state i restored from snapshot i."""
        A = self.n_actions
        if not self.atari:
            return [snapshots[i].restore() for i in range(len(snapshots)) for _ in range(A)]
        self._make_branch_envs(len(snapshots) * A)
        return [snapshots[j // A].restore(into=env)
                for j, env in enumerate(self._branch_envs[: len(snapshots) * A])]

    def _policy(self, obs: np.ndarray, generator: torch.Generator):
        """Logits and sampled one-hot actions for a batch of observations."""
        td = TensorDict({"observation": torch.as_tensor(obs, dtype=torch.float32)},
                        [obs.shape[0]], device=self.device)
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            logits = self.actor(td)["logits"].cpu()  # the CPU generator draws from it
        actions = torch.multinomial(torch.softmax(logits, -1), 1, generator=generator)
        return logits, actions.squeeze(-1).numpy()

    def sample(self) -> TensorDict:
        """One vine batch: ``observation``, ``logits`` (the behaviour), ``action`` (its
        sampled one-hot action), ``advantage_per_action`` and ``q_values`` [N, |A|]."""
        self._calls += 1
        generator = torch.Generator().manual_seed(self.seed * 1_000_003 + self._calls)
        # 1. trunk: rollout-set states and snapshots
        observations, snapshots = [], []
        for _ in range(self.n_states):
            for _ in range(self.stride):
                _, action = self._policy(self._obs[None], generator)
                raw, _, terminated, truncated, _ = self._trunk.step(int(action[0]))
                if terminated or truncated:
                    raw, _ = self._trunk.reset()
                self._obs = self._observe(raw[None])[0]
            observations.append(self._obs.copy())
            snapshots.append(_Snapshot(self._trunk))
        # 2. branches: every (state, action), in lockstep, common random numbers per state
        A, N, H = self.n_actions, self.n_states, self.rollout_length
        branches = self._branches(snapshots)
        q = np.zeros(N * A)
        alive = np.ones(N * A, dtype=bool)
        obs = np.zeros((N * A, *np.shape(observations[0])), dtype=np.float32)
        # (the first branch step overwrites it; later steps read the branches' frames)
        steps, discount = N * self.stride, 1.0
        for t in range(H):
            if t == 0:
                actions = np.tile(np.arange(A), N)  # the tried action
            else:
                # inverse-CDF sampling with one uniform per state, shared by its A
                # branches: common random numbers
                logits, _ = self._policy(obs, generator)
                cdf = torch.softmax(logits, -1).reshape(N, A, A).cumsum(-1)
                u = torch.rand(N, 1, 1, generator=generator)
                actions = (cdf < u).sum(-1).clamp(max=A - 1).reshape(-1).numpy()
            raws, stepped = [], []
            for j, env in enumerate(branches):
                if not alive[j]:
                    continue
                o, r, terminated, truncated, _ = env.step(int(actions[j]))
                steps += 1
                q[j] += discount * r
                raws.append(o)
                stepped.append(j)
                if terminated or truncated:
                    alive[j] = False
            if stepped:
                obs[stepped] = self._observe(np.stack(raws))
            discount *= self.gamma
            if not alive.any():
                break
        self.last_frames = steps
        q = torch.as_tensor(q.reshape(N, A), dtype=torch.float32, device=self.device)
        obs_rs = torch.as_tensor(np.stack(observations), device=self.device)
        td = TensorDict({"observation": obs_rs}, [N], device=self.device)
        with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
            td = self.actor(td)
        probs = torch.softmax(td["logits"], -1)
        td["q_values"] = q
        td["advantage_per_action"] = q - (probs * q).sum(-1, keepdim=True)
        return td
