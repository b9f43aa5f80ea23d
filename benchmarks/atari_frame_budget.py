"""Where a Breakout TRPO frame's time goes on each Atari backend, and the most that c
cores allow the native backend (on all c) to gain over the gymnasium one (on one core).

    bash .ci/venv python benchmarks/atari_frame_budget.py               # 5 rounds
    bash .ci/venv python benchmarks/atari_frame_budget.py --rounds 1    # a smoke run

Builds the TRPO recipe's parts as ``recipes/trpo/train.py`` builds them (the env groups,
the 64-unit policy, the critic, TorchRL's GAE, the trust-region step, the critic's Adam)
for ``config_atari`` on the gymnasium backend (``env=breakout``: one gymnasium ALE env
per copy, all in the main thread) and on the native one (``env=breakout_native``,
``config_atari``'s default: two groups of ``AtariVectorEnv`` copies stepped in turn,
each with its emulator threads), one torch thread for the collection. Each round times
one iteration of each backend in turn, on its own ``collector.frames_per_batch`` batch:

- **collection**: wall time; the main thread's CPU time (``time.thread_time``), **P** on
  the native backend (TorchRL's step, the policy, the bookkeeping: work no other thread
  can take); the process's (``time.process_time``, the C++ emulator threads included),
  **E + P**;
- **the update** (GAE, the trust-region step, the critic's epochs), each part timed, on
  one torch thread (**U₁**) and on one per core (**U_c**), from the same parameters,
  optimizer states and RNG state (put back between the two; the order alternates by
  round).

Per frame, an iteration takes collection + U₁ on the gymnasium backend (its recipe's
``update_threads=null``) and collection + U_c on the native one (``update_threads=auto``
alone), and their ratio estimates ``benchmarks/atari_backends.py``'s
``env=breakout_native`` ÷ gymnasium. The **bound**: with ``c`` cores no schedule of the
native backend's per-frame work, in one process as the recipe runs it, takes less than

    max((E + P + U₁) / c,  P + (GAE₁ + TRPO₁) / c)

per frame: all the work spread perfectly over the cores (this term binds any design,
several processes included), or the main thread's P plus the part of the update that
must wait for the batch and come before the next one (the on-policy order; the critic's
epochs could run beside the next collection) spread perfectly. The gymnasium iteration
divided by it is the most any collector or thread layout can gain from today's
per-frame work on ``c`` cores. The table gives it for this machine's cores and, as a
projection at the same per-core speed with the gymnasium backend still one process, for
4, 8 and 16 (there the P term binds, which a design that splits the Python side over
processes would lift). Medians over rounds; the ratios are taken
within a round.

Writes atari_frame_budget.{json,md} (with the commit and command) into --out (default
benchmarks/results). Reported, never asserted.
"""

from __future__ import annotations

import argparse
import copy
import statistics
import sys
import time
from datetime import date
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir
from torchrl.collectors import Collector
from torchrl.objectives.value import GAE

from torchrl_mirror.envs import make_env
from torchrl_mirror.models import make_critic
from torchrl_mirror.objectives import ConditionalDivergenceLoss, CriticLoss, SurrogateLoss
from torchrl_mirror.optim import MirrorDescent
from torchrl_mirror.training import (
    InterleavedCollector,
    configured_actor,
    fit_critic,
    make_env_groups,
    torch_threads,
    training_env_options,
    update_threads,
)

sys.path.insert(0, str(Path(__file__).parent))
from protocol import recorded_command, write_result  # noqa: E402
from run import git_commit, machine  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BACKENDS = {"gymnasium": ["env=breakout"], "native": ["env=breakout_native"]}
PROJECTED_CORES = (4, 8, 16)
PARTS = ("gae", "trpo", "critic")


def frame_bound(process_cpu: float, main_cpu: float, update_one_thread: dict[str, float],
                cores: int) -> float:
    """The least time per frame any one-process schedule of the native backend's
    per-frame work can take on ``cores`` cores,
    ``max((E + P + U₁) / c, P + (GAE₁ + TRPO₁) / c)``, with ``process_cpu`` = E + P and
    ``main_cpu`` = P (the collection's CPU seconds per frame) and ``update_one_thread``
    the update's parts on one thread (seconds per frame).

    Example:
        >>> update = {"gae": 40e-6, "trpo": 200e-6, "critic": 60e-6}
        >>> round(frame_bound(900e-6, 300e-6, update, 2) * 1e6)   # all the work, spread
        600
        >>> round(frame_bound(900e-6, 300e-6, update, 16) * 1e6)  # P and the serial update
        315
    """
    if cores < 1:
        raise ValueError(f"frame_bound: cores must be ≥ 1, got {cores}")
    everything = (process_cpu + sum(update_one_thread.values())) / cores
    serial = main_cpu + (update_one_thread["gae"] + update_one_thread["trpo"]) / cores
    return max(everything, serial)


class RecipeIteration:
    """One backend's collector and update, built as recipes/trpo/train.py builds them."""

    def __init__(self, cfg, seed: int, frames_per_batch: int):
        torch.manual_seed(seed)
        groups = make_env_groups(make_env, cfg.env.id, cfg.env.num_envs,
                                 groups=cfg.collector.get("interleave", 1), seed=seed,
                                 device=torch.device("cpu"), **training_env_options(cfg))
        env = groups[0]
        obs_dim = env.observation_spec["observation"].shape[-1]
        self.actor = configured_actor(cfg, obs_dim, env.action_spec_unbatched)
        self.critic = make_critic(obs_dim, cfg.model.critic_hidden, cfg.model.activation)
        self.gae = GAE(gamma=cfg.loss.gamma, lmbda=cfg.loss.gae_lambda,
                       value_network=self.critic)
        surrogate = SurrogateLoss(self.actor, normalize_advantage=cfg.loss.normalize_advantage)
        divergence = ConditionalDivergenceLoss(self.actor, direction=cfg.loss.kl_direction)
        self.trpo = MirrorDescent(
            surrogate, divergence, mode="trust_region", max_kl=cfg.optim.max_kl,
            cg_iterations=cfg.optim.cg_iterations, cg_damping=cfg.optim.cg_damping,
            fisher_stride=cfg.optim.get("fisher_stride", 1),
            backtrack_ratio=cfg.optim.backtrack_ratio, max_backtracks=cfg.optim.max_backtracks)
        self.critic_loss = CriticLoss(self.critic)
        self.critic_optim = torch.optim.Adam(self.critic.parameters(), lr=cfg.optim.critic_lr,
                                             fused=True)
        self.epochs, self.minibatch = cfg.optim.critic_epochs, cfg.optim.critic_minibatch
        if len(groups) > 1:
            self.collector = InterleavedCollector(groups, self.actor,
                                                  frames_per_batch=frames_per_batch,
                                                  total_frames=-1)
        else:
            self.collector = Collector(env, self.actor, frames_per_batch=frames_per_batch,
                                       total_frames=-1, device="cpu",
                                       auto_register_policy_transforms=False,
                                       track_traj_ids=False)
        self.batches = iter(self.collector)

    def collect(self):
        """The next batch, and its wall, main-thread and process seconds per frame."""
        wall, main, process = time.perf_counter(), time.thread_time(), time.process_time()
        batch = next(self.batches)
        n = batch.numel()
        return batch, {"wall": (time.perf_counter() - wall) / n,
                       "main_cpu": (time.thread_time() - main) / n,
                       "process_cpu": (time.process_time() - process) / n}

    def _state(self) -> dict:
        return copy.deepcopy({"actor": self.actor.state_dict(),
                              "critic": self.critic.state_dict(),
                              "critic_optim": self.critic_optim.state_dict(),
                              "trpo": self.trpo.state_dict(),
                              "rng": torch.get_rng_state()})

    def _load(self, state: dict) -> None:
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.critic_optim.load_state_dict(state["critic_optim"])
        self.trpo.load_state_dict(state["trpo"])
        torch.set_rng_state(state["rng"])

    def update(self, batch, threads: int) -> dict[str, float]:
        """The recipe's update on ``threads`` torch threads; seconds per frame of each part."""
        n, times = batch.numel(), {}
        with torch_threads(threads):
            start = time.perf_counter()
            with torch.no_grad():
                self.gae(batch)
            times["gae"] = (time.perf_counter() - start) / n
            start = time.perf_counter()
            self.trpo.step(batch)
            times["trpo"] = (time.perf_counter() - start) / n
            start = time.perf_counter()
            fit_critic(self.critic_loss, self.critic_optim, batch.reshape(-1), self.epochs,
                       self.minibatch)
            times["critic"] = (time.perf_counter() - start) / n
        return times

    def both_updates(self, batch, cores: int, cores_first: bool) -> dict[str, dict]:
        """The update on one thread and on ``cores``, from the same state; the second one
        run is kept."""
        before = self._state()
        order = [("all_cores", cores), ("one_thread", 1)]
        if not cores_first:
            order.reverse()
        out = {}
        for k, (name, threads) in enumerate(order):
            if k:
                self._load(before)
            out[name] = self.update(batch, threads)
        return out

    def close(self) -> None:
        self.collector.shutdown()


def round_summary(gym: dict, native: dict, cores: int) -> dict:
    """One round's iteration times per frame, the estimate and the bounds."""
    t_gym = gym["collection"]["wall"] + sum(gym["one_thread"].values())
    t_native = native["collection"]["wall"] + sum(native["all_cores"].values())
    bounds = {c: t_gym / frame_bound(native["collection"]["process_cpu"],
                                     native["collection"]["main_cpu"],
                                     native["one_thread"], c)
              for c in (cores, *PROJECTED_CORES)}
    return {"gymnasium_s_per_frame": t_gym, "native_s_per_frame": t_native,
            "estimate": t_gym / t_native, "bound_by_cores": bounds}


def to_markdown(result: dict) -> str:
    us = 1e6
    cores = result["cores"]
    lines = [f"Breakout TRPO, where a frame's time goes, {result['date']}, commit "
             f"`{result['commit']}`, {result['machine']['cpu']} ({cores} cores), "
             f"`{result['command']}`. Medians over {result['rounds']} rounds, µs per "
             "frame; collection on one torch thread.", "",
             "| backend | collection (wall) | main thread CPU (P) | process CPU (E + P) "
             "| GAE₁ | TRPO step₁ | critic₁ | update, 1 thread | update, every core |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, m in result["medians"].items():
        lines.append(
            f"| {name} | {m['wall'] * us:.0f} | {m['main_cpu'] * us:.0f} | "
            f"{m['process_cpu'] * us:.0f} | {m['gae'] * us:.0f} | {m['trpo'] * us:.0f} | "
            f"{m['critic'] * us:.0f} | {m['update_one_thread'] * us:.0f} | "
            f"{m['update_all_cores'] * us:.0f} |")
    bounds = result["median_bound_by_cores"]
    lines += ["", f"Iteration per frame: gymnasium (collection + update on 1 thread) "
              f"{result['median_gymnasium_s_per_frame'] * us:.0f} µs, native (collection + "
              f"update on {cores} threads) {result['median_native_s_per_frame'] * us:.0f} "
              f"µs: native ÷ gymnasium frames/s **{result['median_estimate']:.2f}** "
              f"(rounds: {', '.join(f'{x:.2f}' for x in result['estimates'])}).", "",
              "The most any one-process schedule of today's native per-frame work on c "
              "cores gains over the gymnasium backend on one, from each round's "
              "max((E + P + U₁) / c, P + (GAE₁ + TRPO₁) / c) per frame (the first term, all "
              "the work spread, binds every design; the second, the main thread's share, a "
              "one-process one). Medians over rounds of noisy measurements: an estimate of "
              "the bound, with the rounds' range.", "",
              "| cores | bound on native ÷ gymnasium | rounds | the term that binds (medians) |",
              "|---|---|---|---|"]
    native = result["medians"]["native"]
    for c, value in bounds.items():
        note = " (this machine)" if int(c) == cores else " (projected, same per-core speed)"
        spread = (native["process_cpu"] + native["update_one_thread"]) / int(c)
        serial = native["main_cpu"] + (native["gae"] + native["trpo"]) / int(c)
        term = "all the work spread" if spread >= serial else "the main thread's P"
        per_round = result["bound_by_cores_rounds"][c]
        lines.append(f"| {c}{note} | {value:.2f} | {min(per_round):.2f}–{max(per_round):.2f} "
                     f"| {term} |")
    lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> dict:
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(prog="atari_frame_budget.py",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--frames-per-batch", type=int, default=None,
                        help="frames per iteration (default: the config's, 4,096)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error(f"--rounds must be ≥ 1, got {args.rounds}")
    with initialize_config_dir(str(ROOT / "recipes" / "trpo"), version_base=None):
        configs = {name: compose("config_atari", overrides=overrides)
                   for name, overrides in BACKENDS.items()}
    fpb = args.frames_per_batch or configs["native"].collector.frames_per_batch
    num_envs = configs["native"].env.num_envs
    if fpb < num_envs or fpb % num_envs:
        parser.error(f"--frames-per-batch must be a positive multiple of env.num_envs="
                     f"{num_envs}, got {fpb}")
    stamp = git_commit(args.out)
    torch.set_num_threads(1)  # the collection's, as the recipe's threads=1
    cores = update_threads(0, threads=1)  # what update_threads=auto gives a lone run
    iterations = {name: RecipeIteration(cfg, args.seed, fpb) for name, cfg in configs.items()}
    try:
        for it in iterations.values():  # a warm-up iteration each, not timed
            batch, _ = it.collect()
            it.update(batch, cores)
        rounds = []
        for r in range(args.rounds):
            measured = {}
            for name, it in iterations.items():
                batch, collection = it.collect()
                measured[name] = {"collection": collection,
                                  **it.both_updates(batch, cores, cores_first=r % 2 == 1)}
            measured["summary"] = round_summary(measured["gymnasium"], measured["native"],
                                                cores)
            rounds.append(measured)
            print(f"round {r}: native ÷ gymnasium {measured['summary']['estimate']:.2f}, "
                  f"bound here {measured['summary']['bound_by_cores'][cores]:.2f}", flush=True)
    finally:
        for it in iterations.values():
            it.close()

    def med(values) -> float:
        return statistics.median(values)

    medians = {}
    for name in BACKENDS:
        rows = [m[name] for m in rounds]
        medians[name] = {key: med([row["collection"][key] for row in rows])
                         for key in ("wall", "main_cpu", "process_cpu")}
        medians[name] |= {part: med([row["one_thread"][part] for row in rows])
                          for part in PARTS}
        medians[name]["update_one_thread"] = med([sum(row["one_thread"].values())
                                                  for row in rows])
        medians[name]["update_all_cores"] = med([sum(row["all_cores"].values())
                                                 for row in rows])
    summaries = [m.pop("summary") for m in rounds]
    result = {
        "date": str(date.today()), "commit": stamp, "machine": machine(), "cores": cores,
        "command": recorded_command("atari_frame_budget.py", argv),
        "frames_per_batch": fpb, "rounds": args.rounds, "seed": args.seed,
        "medians": medians,
        "estimates": [s["estimate"] for s in summaries],
        "median_estimate": med([s["estimate"] for s in summaries]),
        "median_gymnasium_s_per_frame": med([s["gymnasium_s_per_frame"] for s in summaries]),
        "median_native_s_per_frame": med([s["native_s_per_frame"] for s in summaries]),
        "median_bound_by_cores": {str(c): med([s["bound_by_cores"][c] for s in summaries])
                                  for c in summaries[0]["bound_by_cores"]},
        "bound_by_cores_rounds": {str(c): [s["bound_by_cores"][c] for s in summaries]
                                  for c in summaries[0]["bound_by_cores"]},
        "samples": rounds,
    }
    write_result(args.out, "atari_frame_budget", result, to_markdown(result))
    return result


if __name__ == "__main__":
    main()
