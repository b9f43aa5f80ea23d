"""The return of uniformly random play: the floor a learning curve is read against.

    bash .ci/venv python benchmarks/random_play.py --env MinAtar/Breakout-v1 --episodes 200

Plays ``--episodes`` episodes of the env (through ``make_env``, as the recipes build it)
with actions drawn uniformly from its action spec, the envs seeded ``--seed``, and
writes the mean episode return, its standard error and the episode count to
``benchmarks/results/random_play_<env>.json`` with the git commit. Reported, never
asserted.

``--backend ale_vector`` plays an ALE id on the native backend (ale-py's C++
``AtariVectorEnv``; the file is then ``random_play_<env>_ale_vector.json``). Random play
never looks at the frames, so the two backends' random returns differ only if their
dynamics do (sticky actions, episode ends), not their resize kernels.

    bash .ci/venv python benchmarks/random_play.py --env ALE/Breakout-v5 --episodes 1000 \
        --backend ale_vector
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from datetime import date
from pathlib import Path

import torch
from torchrl.envs.utils import step_mdp

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from run import git_commit  # noqa: E402

from torchrl_mirror.envs import make_env  # noqa: E402


def random_returns(env_id: str, episodes: int, seed: int, copies: int = 16,
                   chunk: int = 500, backend: str = "gymnasium") -> list[float]:
    """The first ``episodes`` finished episode returns of random play on ``copies``
    batched envs (``backend``: make_env's), stepped in rollouts of ``chunk`` steps that
    carry on from each other (TorchRL resets each finished copy)."""
    torch.manual_seed(seed)
    env = make_env(env_id, num_envs=copies, seed=seed, backend=backend)
    returns: list[float] = []
    last = None
    while len(returns) < episodes:
        rollout = env.rollout(chunk, break_when_any_done=False, tensordict=last,
                              auto_reset=last is None)
        done = rollout["next", "done"].squeeze(-1)
        # order the finished episodes by step, then copy, so the count cut is fair
        returns += rollout["next", "episode_reward"].squeeze(-1).T[done.T].tolist()
        last = env.maybe_reset(step_mdp(rollout[..., -1]))  # reset the copies just done
    env.close()
    return returns[:episodes]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="MinAtar/Breakout-v1")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--backend", default="gymnasium",
                        help="make_env's env.backend: gymnasium, or ale_vector for ALE ids")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    try:
        returns = random_returns(args.env, args.episodes, args.seed, backend=args.backend)
    except ValueError as err:  # make_env's refusal names the setting
        print(f"error: {err}", file=sys.stderr)
        raise SystemExit(2) from None
    mean = sum(returns) / len(returns)
    sd = math.sqrt(sum((r - mean) ** 2 for r in returns) / max(len(returns) - 1, 1))
    backend = [] if args.backend == "gymnasium" else [f"--backend {args.backend}"]
    result = {"env": args.env, "backend": args.backend, "episodes": len(returns),
              "seed": args.seed,
              "mean_return": mean, "standard_error": sd / math.sqrt(len(returns)),
              "date": str(date.today()), "commit": git_commit(),
              "command": " ".join(["bash .ci/venv python benchmarks/random_play.py",
                                   f"--env {args.env} --episodes {args.episodes}",
                                   f"--seed {args.seed}", *backend,
                                   *([f"--out {args.out}"] if args.out and
                                     not args.out.is_absolute() else [])])}
    name = args.env.replace("/", "_") + "".join(f"_{args.backend}" for _ in backend)
    out = args.out or HERE / "results" / f"random_play_{name}.json"
    out.write_text(json.dumps(result, indent=1) + "\n")
    print(f"{args.env}: random play {mean:.3f} ± {result['standard_error']:.3f} "
          f"(standard error) over {len(returns)} episodes; wrote {out}")


if __name__ == "__main__":
    main()
