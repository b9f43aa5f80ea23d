r"""Batched physics: gymnasium's own CartPole-v1, Acrobot-v1 and Pendulum-v1 equations,
computed for all copies of a ``SyncVectorEnv`` in one NumPy call per step (``make_env(...,
physics="batched")``, a recipe's ``env.physics=batched``).

A ``SyncVectorEnv`` steps its copies one by one in Python. On Acrobot-v1 most of that
time is the unwrapped env's fourth-order Runge–Kutta step on a 5-vector, some twenty
NumPy calls on scalars per copy; a py-spy profile of the TRPO recipe with 32 copies put
57% of its collection there. :class:`BatchedPhysicsVectorEnv` computes the next state,
the termination and the observation of every copy at once with the same expressions in
the same order (float64 state, float32 observations and, on Pendulum, the float32 torque
gymnasium's step computes with), writes each copy's result into its unwrapped env and
then steps the copies as ``SyncVectorEnv`` does, so every wrapper (``TimeLimit``,
:class:`~torchrl_mirror.envs.StaggeredStart`, ...) runs unchanged and only the unwrapped
env's arithmetic is skipped. Resets, seeding and the random initial states are
gymnasium's own (each copy resets itself), and :func:`~torchrl_mirror.envs.env_state`
saves and restores the copies as before.

The MDP is unchanged, to the bit: ``tests/envs/test_batched_physics.py`` steps both ways
from the same seeds with the same actions, resets included, and requires identical
observations, rewards, terminations and truncations. (Squares are taken as the source
takes them, C's ``pow`` on each scalar, since an array's ``x**2`` is ``x*x`` and differs
in the last bit about once in a thousand values; NumPy's sine and cosine agree.) Copies
whose constants differ from each other or from the batch's assumptions
(``torque_noise_max``, ``book_or_nips="nips"``, a render mode, a state of another dtype)
make every copy step gymnasium's way for that step; a wrapper between the vector env and
the unwrapped env that changes the action, or resets the copy inside ``step``, sends that
copy down gymnasium's path (the precomputed result is only taken for the state and the
action it was computed from).

Example:
    >>> env = make_batched_vector_env("Acrobot-v1", 4)
    >>> obs, _ = env.reset(seed=0)
    >>> obs, reward, terminated, truncated, _ = env.step(np.array([0, 1, 2, 0]))
    >>> obs.shape, reward.tolist()
    ((4, 6), [-1.0, -1.0, -1.0, -1.0])
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np
from gymnasium.envs.classic_control.acrobot import AcrobotEnv
from gymnasium.envs.classic_control.cartpole import CartPoleEnv
from gymnasium.envs.classic_control.pendulum import PendulumEnv
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.vector.utils import iterate

__all__ = ["PHYSICS_MODES", "BatchedPhysicsVectorEnv", "has_batched_physics",
           "make_batched_vector_env", "acrobot_batch_step", "cartpole_batch_step",
           "pendulum_batch_step"]

PHYSICS_MODES = ("gymnasium", "batched", "auto")
"""``make_env``'s ``physics=``: ``"gymnasium"`` (each copy computes its own step),
``"batched"`` (:class:`BatchedPhysicsVectorEnv`, for the ids of
:func:`has_batched_physics` only) or ``"auto"`` (batched where the id has it, gymnasium's
otherwise: the recipes' default)."""

_PENDING = "_batched_step"  # the unwrapped env's precomputed step, consumed by its step()


def _same_action(a, b) -> bool:
    """Whether the action reaching the unwrapped env is the one the batch used: same type,
    dtype, shape and values (a wrapper that changes it sends the copy down gymnasium's
    own path)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    return bool(a == b)


def _precompute(envs: list[gym.Env], actions: list, batch_step) -> None:
    """``batch_step`` (``cartpole_batch_step``, ...) on every copy's state and action at
    once; copy i keeps row i of each result, with the state and the action it was
    computed from (see :func:`_take_pending`)."""
    states = np.stack([e.state for e in envs]).astype(np.float64)
    results = batch_step(envs[0], states, np.asarray(actions))
    for i, e in enumerate(envs):
        rows = (r[i].copy() if isinstance(r[i], np.ndarray) else r[i] for r in results)
        e.__dict__[_PENDING] = (e.state, actions[i], *rows)


def _take_pending(env: gym.Env, action):
    """The result precomputed for ``env`` (removed from it), or ``None`` when there is
    none or it no longer applies: the state changed since (a wrapper reset the copy) or
    the action is not the one it was computed for."""
    pending = env.__dict__.pop(_PENDING, None)
    if pending is None or pending[0] is not env.state or not _same_action(action, pending[1]):
        return None
    return pending[2:]


def _sq(x: np.ndarray) -> np.ndarray:
    """``x**2`` element by element as NumPy computes it on one scalar of ``x``'s dtype
    (C's ``pow``), which the source does; an array's ``x**2`` is ``x*x`` and differs
    from it in the last bit about once in a thousand values. A list of 32 scalars costs a
    few microseconds."""
    if x.dtype == np.float64:
        return np.array([v**2 for v in x.tolist()], dtype=np.float64)
    return np.array([v**2 for v in x], dtype=x.dtype)


def _wrap(x: np.ndarray, m: float, M: float) -> np.ndarray:
    """gymnasium's ``acrobot.wrap`` elementwise: the same subtractions, the same order."""
    diff = M - m
    while (above := x > M).any():
        x = np.where(above, x - diff, x)
    while (below := x < m).any():
        x = np.where(below, x + diff, x)
    return x


def _acrobot_derivatives(env: AcrobotEnv, y: np.ndarray) -> np.ndarray:
    """``AcrobotEnv._dsdt`` (the book's equations) on rows ``y = [θ1, θ2, θ̇1, θ̇2, a]``."""
    m1, m2 = env.LINK_MASS_1, env.LINK_MASS_2
    l1, lc1, lc2 = env.LINK_LENGTH_1, env.LINK_COM_POS_1, env.LINK_COM_POS_2
    I1 = I2 = env.LINK_MOI  # noqa: N806 (the source's names)
    g = 9.8
    a, theta1, theta2, dtheta1, dtheta2 = y[:, 4], y[:, 0], y[:, 1], y[:, 2], y[:, 3]
    d1 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * np.cos(theta2)) + I1 + I2
    d2 = m2 * (lc2**2 + l1 * lc2 * np.cos(theta2)) + I2
    phi2 = m2 * lc2 * g * np.cos(theta1 + theta2 - np.pi / 2.0)
    phi1 = (
        -m2 * l1 * lc2 * _sq(dtheta2) * np.sin(theta2)
        - 2 * m2 * l1 * lc2 * dtheta2 * dtheta1 * np.sin(theta2)
        + (m1 * lc1 + m2 * l1) * g * np.cos(theta1 - np.pi / 2)
        + phi2
    )
    ddtheta2 = (
        a + d2 / d1 * phi1 - m2 * l1 * lc2 * _sq(dtheta1) * np.sin(theta2) - phi2
    ) / (m2 * lc2**2 + I2 - _sq(d2) / d1)
    ddtheta1 = -(d2 * ddtheta2 + phi1) / d1
    return np.stack([dtheta1, dtheta2, ddtheta1, ddtheta2, np.zeros_like(a)], axis=1)


def acrobot_batch_step(env: AcrobotEnv, states: np.ndarray, actions: np.ndarray):
    """``AcrobotEnv.step``'s arithmetic for rows of ``states`` (θ1, θ2, θ̇1, θ̇2) and
    integer ``actions``, with ``env``'s constants: (next states float64 [N, 4], terminated
    [N] bool, observations float32 [N, 6]). One RK4 step of length ``env.dt``, angles
    wrapped to [−π, π], velocities clipped, terminal when −cos θ1 − cos(θ1 + θ2) > 1."""
    torque = np.asarray(env.AVAIL_TORQUE, dtype=np.float64)[np.asarray(actions, dtype=np.int64)]
    y0 = np.concatenate([np.asarray(states, dtype=np.float64), torque[:, None]], axis=1)
    dt = env.dt - 0  # rk4's t[1] - t[0] with t = [0, dt]
    dt2 = dt / 2.0
    k1 = _acrobot_derivatives(env, y0)
    k2 = _acrobot_derivatives(env, y0 + dt2 * k1)
    k3 = _acrobot_derivatives(env, y0 + dt2 * k2)
    k4 = _acrobot_derivatives(env, y0 + dt * k3)
    ns = (y0 + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4))[:, :4]
    ns[:, 0] = _wrap(ns[:, 0], -np.pi, np.pi)
    ns[:, 1] = _wrap(ns[:, 1], -np.pi, np.pi)
    ns[:, 2] = np.minimum(np.maximum(ns[:, 2], -env.MAX_VEL_1), env.MAX_VEL_1)
    ns[:, 3] = np.minimum(np.maximum(ns[:, 3], -env.MAX_VEL_2), env.MAX_VEL_2)
    terminated = -np.cos(ns[:, 0]) - np.cos(ns[:, 1] + ns[:, 0]) > 1.0
    obs = np.stack([np.cos(ns[:, 0]), np.sin(ns[:, 0]), np.cos(ns[:, 1]), np.sin(ns[:, 1]),
                    ns[:, 2], ns[:, 3]], axis=1).astype(np.float32)
    return ns, terminated, obs


def pendulum_batch_step(env: PendulumEnv, states: np.ndarray, actions: np.ndarray):
    """``PendulumEnv.step``'s arithmetic for rows of ``states`` (θ, θ̇) and torques
    ``actions`` [N, 1], with ``env``'s constants: (next states float64 [N, 2], rewards [N]
    float64, observations float32 [N, 3], the clipped torques). The torque keeps its dtype
    (float32 from TorchRL), as gymnasium's arithmetic does under NumPy's promotion rules."""
    th, thdot = states[:, 0], states[:, 1]
    g, m, l, dt = env.g, env.m, env.l, env.dt  # noqa: E741 (the source's names)
    u = np.clip(np.asarray(actions), -env.max_torque, env.max_torque)[:, 0]
    costs = _sq((th + np.pi) % (2 * np.pi) - np.pi) + 0.1 * _sq(thdot) + 0.001 * _sq(u)
    newthdot = thdot + (3 * g / (2 * l) * np.sin(th) + 3.0 / (m * l**2) * u) * dt
    newthdot = np.clip(newthdot, -env.max_speed, env.max_speed)
    newth = th + newthdot * dt
    ns = np.stack([newth, newthdot], axis=1)
    obs = np.stack([np.cos(ns[:, 0]), np.sin(ns[:, 0]), ns[:, 1]], axis=1).astype(np.float32)
    return ns, -costs, obs, u


def cartpole_batch_step(env: CartPoleEnv, states: np.ndarray, actions: np.ndarray):
    """``CartPoleEnv.step``'s arithmetic for rows of ``states`` (x, ẋ, θ, θ̇) and actions
    in {0, 1}, with ``env``'s constants: (next states float64 [N, 4], terminated [N] bool,
    observations float32 [N, 4])."""
    x, x_dot, theta, theta_dot = (states[:, i] for i in range(4))
    force = np.where(np.asarray(actions) == 1, env.force_mag, -env.force_mag)
    costheta, sintheta = np.cos(theta), np.sin(theta)
    temp = (force + env.polemass_length * np.square(theta_dot) * sintheta) / env.total_mass
    thetaacc = (env.gravity * sintheta - costheta * temp) / (
        env.length * (4.0 / 3.0 - env.masspole * np.square(costheta) / env.total_mass))
    xacc = temp - env.polemass_length * thetaacc * costheta / env.total_mass
    if env.kinematics_integrator == "euler":
        x = x + env.tau * x_dot
        x_dot = x_dot + env.tau * xacc
        theta = theta + env.tau * theta_dot
        theta_dot = theta_dot + env.tau * thetaacc
    else:  # semi-implicit euler
        x_dot = x_dot + env.tau * xacc
        x = x + env.tau * x_dot
        theta_dot = theta_dot + env.tau * thetaacc
        theta = theta + env.tau * theta_dot
    ns = np.stack([x, x_dot, theta, theta_dot], axis=1)
    terminated = ((x < -env.x_threshold) | (x > env.x_threshold)
                  | (theta < -env.theta_threshold_radians)
                  | (theta > env.theta_threshold_radians))
    return ns, terminated, ns.astype(np.float32)


class _BatchedCartPole(CartPoleEnv):
    """gymnasium's ``CartPoleEnv`` whose ``step`` takes the result
    :class:`BatchedPhysicsVectorEnv` precomputed for it (its own arithmetic otherwise, and
    always after a termination, where gymnasium counts and warns)."""

    STATE_DTYPES = (np.dtype(np.float64),)  # what reset and step leave (a float32 state
                                            # set by hand takes gymnasium's path)
    batch_step = staticmethod(cartpole_batch_step)

    def step(self, action):
        pending = _take_pending(self, action)
        if pending is None or self.steps_beyond_terminated is not None:
            return super().step(action)
        assert self.action_space.contains(action), f"{action!r} ({type(action)}) invalid"
        self.state, terminated, obs = pending
        terminated = bool(terminated)
        if terminated:
            self.steps_beyond_terminated = 0
            reward = -1.0 if self._sutton_barto_reward else 1.0
        else:
            reward = 0.0 if self._sutton_barto_reward else 1.0
        return obs, reward, terminated, False, {}

    @staticmethod
    def constants(env: CartPoleEnv) -> tuple:
        """What the batch reads from one copy; the copies must agree on it (and not render)."""
        return (env.gravity, env.masspole, env.total_mass, env.length, env.polemass_length,
                env.force_mag, env.tau, env.kinematics_integrator, env.x_threshold,
                env.theta_threshold_radians, env._sutton_barto_reward, env.render_mode is None)



class _BatchedAcrobot(AcrobotEnv):
    """gymnasium's ``AcrobotEnv`` whose ``step`` takes the result
    :class:`BatchedPhysicsVectorEnv` precomputed for it (its own arithmetic otherwise)."""

    STATE_DTYPES = (np.dtype(np.float32), np.dtype(np.float64))  # reset's, step's
    batch_step = staticmethod(acrobot_batch_step)

    def step(self, a):
        pending = _take_pending(self, a)
        if pending is None or not isinstance(a, int | np.integer):  # gymnasium's TypeError
            return super().step(a)
        self.state, terminated, obs = pending
        terminated = bool(terminated)
        return obs, -1.0 if not terminated else 0.0, terminated, False, {}

    @staticmethod
    def constants(env: AcrobotEnv) -> tuple:
        """What the batch reads from one copy; the copies must agree on it (and have no
        torque noise, the book's equations and no rendering)."""
        return (env.dt, env.LINK_LENGTH_1, env.LINK_MASS_1, env.LINK_MASS_2,
                env.LINK_COM_POS_1, env.LINK_COM_POS_2, env.LINK_MOI, env.MAX_VEL_1,
                env.MAX_VEL_2, tuple(env.AVAIL_TORQUE),
                env.torque_noise_max == 0 and env.book_or_nips == "book"
                and env.render_mode is None)



class _BatchedPendulum(PendulumEnv):
    """gymnasium's ``PendulumEnv`` whose ``step`` takes the result
    :class:`BatchedPhysicsVectorEnv` precomputed for it (its own arithmetic otherwise)."""

    STATE_DTYPES = (np.dtype(np.float64),)
    batch_step = staticmethod(pendulum_batch_step)

    def step(self, u):
        pending = _take_pending(self, u)
        if pending is None:
            return super().step(u)
        self.state, reward, obs, self.last_u = pending
        return obs, reward, False, False, {}

    @staticmethod
    def constants(env: PendulumEnv) -> tuple:
        """What the batch reads from one copy; the copies must agree on it (and not render)."""
        return env.g, env.m, env.l, env.dt, env.max_torque, env.max_speed, env.render_mode is None



_BATCHED = {  # gymnasium's entry point → the class that takes precomputed steps
    "gymnasium.envs.classic_control.acrobot:AcrobotEnv": _BatchedAcrobot,
    "gymnasium.envs.classic_control.pendulum:PendulumEnv": _BatchedPendulum,
    "gymnasium.envs.classic_control.cartpole:CartPoleEnv": _BatchedCartPole,
}


def has_batched_physics(env_id: str) -> bool:
    """Whether ``env_id`` is one of gymnasium's envs this module batches (CartPole-v1,
    Acrobot-v1, Pendulum-v1, and any id registered on their classes, such as CartPole-v0).

    Example:
        >>> has_batched_physics("Acrobot-v1"), has_batched_physics("MountainCar-v0")
        (True, False)
    """
    return env_id in gym.registry and gym.spec(env_id).entry_point in _BATCHED


def batched_env_thunk(env_id: str, wrap: Callable[[gym.Env], gym.Env] | None = None):
    """A constructor of one copy for :class:`BatchedPhysicsVectorEnv`: ``gym.make`` of
    ``env_id``'s spec (its ``TimeLimit`` and checkers) with the batchable class as entry
    point, then ``wrap`` (e.g. :class:`~torchrl_mirror.envs.StaggeredStart`)."""
    import dataclasses

    spec = gym.spec(env_id)
    if spec.entry_point not in _BATCHED:
        raise ValueError(f"env.physics=batched: {env_id!r} has no batched physics; "
                         "it serves CartPole-v1, Acrobot-v1 and Pendulum-v1")
    spec = dataclasses.replace(spec, entry_point=_BATCHED[spec.entry_point])

    def build():
        env = gym.make(spec)
        return wrap(env) if wrap is not None else env

    return build


class BatchedPhysicsVectorEnv(SyncVectorEnv):
    """A ``SyncVectorEnv`` (autoreset ``DISABLED`` unless ``autoreset_mode=`` says
    otherwise; TorchRL's ``GymWrapper`` resets copies itself) whose copies' physics is
    computed in one batched call per step; see the module docstring. If any copy cannot
    be batched (constants that differ, no state yet), all of them step gymnasium's way.
    """

    def __init__(self, env_fns, **kwargs) -> None:
        kwargs.setdefault("autoreset_mode", AutoresetMode.DISABLED)
        super().__init__(env_fns, **kwargs)
        self._unwrapped = [e.unwrapped for e in self.envs]
        kinds = {type(e) for e in self._unwrapped}
        self._kind = kinds.pop() if len(kinds) == 1 else None
        if self._kind not in _BATCHED.values():
            raise ValueError("BatchedPhysicsVectorEnv: every copy must be built by "
                             "batched_env_thunk of one id")

    def step(self, actions):
        per_copy = list(iterate(self.action_space, actions))
        envs = self._unwrapped
        constants = self._kind.constants(envs[0])
        dtypes = self._kind.STATE_DTYPES
        if constants[-1] and all(getattr(e, "state", None) is not None
                                 and e.state.dtype in dtypes
                                 and self._kind.constants(e) == constants for e in envs):
            _precompute(envs, per_copy, self._kind.batch_step)
        try:
            return super().step(actions)
        finally:  # nothing left over for a later step (or for env_state)
            for e in envs:
                e.__dict__.pop(_PENDING, None)


def make_batched_vector_env(env_id: str, num_envs: int,
                            wrap: Callable[[gym.Env], gym.Env] | None = None
                            ) -> BatchedPhysicsVectorEnv:
    """``num_envs`` copies of ``env_id`` (CartPole-v1, Acrobot-v1 or Pendulum-v1) in a
    :class:`BatchedPhysicsVectorEnv`, each ``wrap``-ped if given (a wrapper that changes
    the action or resets inside ``step`` makes its copy take gymnasium's path)."""
    return BatchedPhysicsVectorEnv([batched_env_thunk(env_id, wrap)] * num_envs)
