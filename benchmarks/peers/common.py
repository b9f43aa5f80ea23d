"""What every peer script shares: the protocol's evaluation, its clock and the result file.

Peer scripts run in the peer's own interpreter (``--peer-python``), so this file needs only
gymnasium and numpy; it never imports torchrl_mirror.

The evaluation follows the protocol (docs/benchmarks.md): ``episodes`` episodes of the
deterministic policy, one on each of ``episodes`` separate envs, at frame 0 and at the first
update boundary at or after every ``interval`` frames, and once more at the end. Env ``i``
is seeded ``10000 + episodes·seed + i`` once, by a reset when the evaluator is made (so runs
with different seeds evaluate on disjoint envs), and every evaluation plays each env's next
start, as the recipes' evaluation envs do (``torchrl_mirror.training.make_evaluator``): for
the same seed, both play the same starts at every evaluation (tested on Pendulum and
CartPole, ``tests/test_evaluation_draws.py``; before 2026-12-22 the recipes' evaluator
skipped a start for every episode that ended, ``benchmarks/evaluation_draws.py``). Time
spent evaluating is kept out of the training wall time.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from importlib.metadata import PackageNotFoundError, version

import gymnasium as gym
import numpy as np

EVAL_SEED_OFFSET = 10_000


def evaluation_seed(seed: int, episodes: int) -> int:
    """The first evaluation env's seed, ``10000 + episodes·seed``: the same number as
    ``torchrl_mirror.training.evaluation_seed`` (tested), restated here because peers run
    in interpreters without torchrl_mirror."""
    return EVAL_SEED_OFFSET + episodes * seed


def parse_args(description: str,
               extend: Callable[[argparse.ArgumentParser], None] | None = None
               ) -> argparse.Namespace:
    """The protocol's arguments; ``extend(parser)`` adds a peer's own."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--env", default="CartPole-v1")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--frames", type=int, default=100_000)
    parser.add_argument("--interval", type=int, default=5_000)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--out", required=True)
    if extend is not None:
        extend(parser)
    return parser.parse_args()


class ProtocolEvaluator:
    """``evaluator(act)``: the mean return of one episode of ``act`` (observation → action)
    on each of ``episodes`` envs. Env ``i`` is seeded ``evaluation_seed(seed, episodes) + i``
    by a reset when the evaluator is made, as the recipes' evaluation envs are (TorchRL's
    ``set_seed`` resets the env it seeds); every call then plays each env's next start."""

    def __init__(self, env_id: str, seed: int, episodes: int):
        self.envs = [gym.make(env_id) for _ in range(episodes)]
        first = evaluation_seed(seed, episodes)
        for i, env in enumerate(self.envs):  # seeded by a reset, as TorchRL's set_seed does
            env.reset(seed=first + i)

    def __call__(self, act: Callable[[np.ndarray], np.ndarray]) -> float:
        returns = []
        for env in self.envs:
            obs, _ = env.reset()  # the next start of the env's seeded RNG
            total, done = 0.0, False
            while not done:
                obs, reward, terminated, truncated, _ = env.step(act(obs))
                total += float(reward)
                done = terminated or truncated
            returns.append(total)
        return float(np.mean(returns))

    def close(self) -> None:
        for env in self.envs:
            env.close()


class ProtocolClock:
    """Evaluates on the protocol's schedule and keeps evaluation time out of training time.

    Call ``maybe_evaluate(frames)`` at every update boundary and ``finish(frames)`` once.
    """

    def __init__(self, act: Callable[[np.ndarray], np.ndarray], env_id: str, seed: int,
                 interval: int, episodes: int):
        self.act, self.evaluator = act, ProtocolEvaluator(env_id, seed, episodes)
        self.interval, self.episodes = interval, episodes
        self.curve: list[tuple[int, float]] = []
        self.next_eval = 0
        self.eval_seconds = 0.0
        self.start = time.perf_counter()

    def evaluate_now(self, frames: int) -> None:
        start = time.perf_counter()
        self.curve.append((int(frames), self.evaluator(self.act)))
        self.eval_seconds += time.perf_counter() - start
        while self.next_eval <= frames:
            self.next_eval += self.interval

    def maybe_evaluate(self, frames: int) -> None:
        if frames >= self.next_eval:
            self.evaluate_now(frames)

    def finish(self, frames: int) -> float:
        """Final evaluation (unless one just happened); returns the training seconds."""
        wall = time.perf_counter() - self.start - self.eval_seconds
        if not self.curve or self.curve[-1][0] != frames:
            self.evaluate_now(frames)
        self.evaluator.close()
        return wall


def package_versions(*names: str) -> dict[str, str]:
    out = {}
    for name in names:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


def write_result(path: str, *, library: str, algorithm: str, env: str, seed: int, frames: int,
                 wall_s: float, curve: list, settings: dict, versions: dict,
                 behaviour: list | None = None) -> None:
    """The run's JSON file; ``behaviour``: optional per-iteration diagnostics (a list of
    dicts), as the recipes' ``summary.json`` has."""
    returns = [r for _, r in curve]
    extra = {} if behaviour is None else {"behaviour": behaviour}
    with open(path, "w") as f:
        json.dump({"library": library, "algorithm": algorithm, "env": env, "seed": seed,
                   "frames": int(frames), "wall_s": wall_s, "fps": frames / max(wall_s, 1e-9),
                   "final_eval_return": returns[-1], "best_eval_return": max(returns),
                   "eval_curve": curve, "settings": settings, "versions": versions, **extra},
                  f, indent=1, default=str)
