"""How much of "stable at the threshold" is the evaluation's draw of start states.

    bash .ci/venv python benchmarks/evaluation_draws.py --train-seeds 0,10,21 --seeds 5-9 \\
        --out benchmarks/results/pendulum_evaluation_draws

Trains the TRPO recipe (``--config-name``, default ``config_pendulum``, at the suite's
budget and evaluation interval) on each ``--train-seeds`` seed, then holds each final
policy fixed and replays the evaluations a run with seed ``s`` of ``--seeds`` makes
(``--evaluations`` of them: 21 in a 100k-frame run evaluated every 5,000 frames), once
with the recipes' evaluator (``torchrl_mirror.training.make_evaluator`` with
``evaluation_seed(s, 10)``) and once with the peers' (``benchmarks/peers/common.py``'s
``ProtocolEvaluator``, the same env seeds). A fixed policy's returns then differ only by
the start states each evaluation draws: if every good policy falls below the threshold
at a seed's last evaluation, no training config can make that seed "stable".

Both evaluators seed the same envs and play each env's next start at every evaluation.
Until 2026-12-22 the recipes' evaluator did not: it reset each copy again when its
episode ended and did not undo that draw, so on Pendulum (200-step episodes, all copies
ending together) its evaluation k played start 2k − 1
(``benchmarks/results/pendulum_evaluation_draws``, commit ccee429, shows that state).
Writes ``evaluation_draws.json`` and ``.md`` (commit, command, machine). Reported, never
asserted.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from datetime import date
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parent / "peers"))
from protocol import EVAL_EPISODES, EVAL_INTERVAL, THRESHOLDS, recorded_command, write_result  # noqa: E402
from run import git_commit, machine  # noqa: E402
from seed_sweep import load_final_actor, parse_seeds, run_sweep  # noqa: E402


def numpy_policy(actor):
    """``act(observation) → action`` for the peers' evaluator: the actor's deterministic
    action on one observation."""
    import torch
    from tensordict import TensorDict
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    def act(obs: np.ndarray) -> np.ndarray:
        td = TensorDict({"observation": torch.as_tensor(obs, dtype=torch.float32)[None]}, [1])
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            return actor(td)["action"][0].numpy()

    return act


def replay(actor, env_id: str, seed: int, evaluations: int, max_steps: int) -> dict:
    """The ``evaluations`` returns a run with ``seed`` would record for this fixed policy,
    under the recipes' evaluator and under the peers'."""
    from common import ProtocolEvaluator

    from torchrl_mirror.training.evaluation import evaluation_seed, make_evaluator

    ours = make_evaluator(actor, env_id, EVAL_EPISODES, max_steps,
                          seed=evaluation_seed(seed, EVAL_EPISODES))
    peers = ProtocolEvaluator(env_id, seed, EVAL_EPISODES)
    act = numpy_policy(actor)
    result = {"ours": [ours() for _ in range(evaluations)],
              "peers": [peers(act) for _ in range(evaluations)]}
    peers.close()
    ours.env.close()
    return result


def markdown(records: list[dict], meta: dict, threshold: float) -> str:
    seeds = sorted({r["seed"] for r in records})
    lines = [f"Trained policies replayed on each seed's evaluations; {meta['date']}, commit "
             f"{meta['commit']}, `{meta['command']}`. Each cell: the last evaluation's "
             f"return under the recipes' evaluator / the peers' (below {threshold:g}: "
             "**bold**).", "",
             "| policy (training seed, final policy's 500-episode mean) | "
             + " | ".join(f"seed {s}" for s in seeds) + " |",
             "|---|" + "---|" * len(seeds)]

    def cell(value: float) -> str:
        return f"**{value:.0f}**" if value < threshold else f"{value:.0f}"

    for train_seed in sorted({r["train_seed"] for r in records}):
        rows = {r["seed"]: r for r in records if r["train_seed"] == train_seed}
        score = rows[seeds[0]]["final_policy_return"]
        lines.append(f"| {train_seed} ({score:.1f}) | " + " | ".join(
            f"{cell(rows[s]['ours'][-1])} / {cell(rows[s]['peers'][-1])}" for s in seeds)
            + " |")
    for side in ("ours", "peers"):
        below = [sum(v < threshold for v in r[side]) for r in records]
        total = sum(len(r[side]) for r in records)
        lines.append(f"\n{'Recipes' if side == 'ours' else 'Peers'}' evaluator: "
                     f"{sum(below)} of {total} evaluations below {threshold:g} "
                     f"(median per policy and seed {statistics.median(below):g}).")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    from seed_sweep import final_policy_return

    argv = sys.argv[1:] if argv is None else argv
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config-name", default="config_pendulum")
    p.add_argument("--train-seeds", default="0,10,21", help="FIRST-LAST or a comma list")
    p.add_argument("--seeds", default="5-9", help="the seeds whose evaluations are replayed")
    p.add_argument("--frames", type=int, default=100_000)
    p.add_argument("--evaluations", type=int, default=21)
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    train_seeds, seeds = parse_seeds(args.train_seeds), parse_seeds(args.seeds)
    if args.evaluations < 1:
        raise SystemExit(f"--evaluations: must be ≥ 1, got {args.evaluations}")
    commit = git_commit(args.out)
    records = []
    with tempfile.TemporaryDirectory() as tmp:
        run_sweep("trpo", train_seeds, args.config_name,
                  [f"collector.total_frames={args.frames}",
                   f"eval.interval_frames={EVAL_INTERVAL}"], Path(tmp))
        for train_seed in train_seeds:
            run_dir = Path(tmp) / str(train_seed)
            actor, cfg = load_final_actor(run_dir)
            score, _ = final_policy_return(run_dir, 500, train_seed)
            for seed in seeds:
                records.append({"train_seed": train_seed, "seed": seed, "env": cfg.env.id,
                                "final_policy_return": score,
                                **replay(actor, cfg.env.id, seed, args.evaluations,
                                         cfg.eval.max_steps)})
    env_id = records[0]["env"]
    meta = {"date": str(date.today()), "commit": commit,
            "command": recorded_command("evaluation_draws.py", argv), "machine": machine()}
    args.out.mkdir(parents=True, exist_ok=True)
    write_result(args.out, "evaluation_draws", {"meta": meta, "records": records},
                 markdown(records, meta, THRESHOLDS[env_id]))


if __name__ == "__main__":
    main()
