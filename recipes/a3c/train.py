"""A3C: dual averaging with the conditional entropy R_C, from asynchronous workers
(report §2.3, eqs. 19-20 and 37-38).

Every worker owns an environment and a TorchRL collector over the *shared* actor. After
each rollout of ``collector.t_max`` steps it computes n-step returns (TorchRL's GAE with
λ = 1, or GAE with ``loss.gae_lambda``) and updates the shared parameters lock-free
(Hogwild) with a shared optimizer (RMSProp as in the paper, Adam by config):

* ``variant=a3c``: one step on −(surrogate + β H(π)) per rollout: approximate dual
  averaging with η = 1/β held fixed, as A3C does;
* ``variant=dual_averaging``: Neu et al.'s fix: each rollout's regularized subproblem
  gets ``dual_averaging.inner_steps`` steps, its entropy coefficient 1/η_k falls as η_k
  grows, and the returns are those of the regularized reward r − log π / η_k.

The critic is fitted on the same returns. The parent process evaluates, logs and
checkpoints, pausing the workers between their updates; a worker that raises or dies
ends the run within a second with its rank and reason, a checkpoint and status 1;
Ctrl-C stops every worker and writes a resumable checkpoint (status 130).
``backend=ray`` replaces the processes by TorchRL's Ray collector (asynchronous) feeding
one learner.

    python recipes/a3c/train.py                                   # CartPole-v1, 2 workers
    python recipes/a3c/train.py variant=dual_averaging
    python recipes/a3c/train.py --config-name config_atari        # the report's pixel setup
    python recipes/a3c/train.py backend=ray workers=2
"""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import NoReturn

import torch
import torch.multiprocessing as mp
from omegaconf import DictConfig, OmegaConf
from torchrl.collectors import Collector
from torchrl.objectives.value import GAE

from torchrl_mirror.envs import make_env
from torchrl_mirror.exact import StepSizeSchedule
from torchrl_mirror.models import ACTIVATIONS, make_critic
from torchrl_mirror.objectives import ConditionalEntropyLoss, CriticLoss, SurrogateLoss
from torchrl_mirror.optim import (
    LR_SCHEDULES,
    OPTIMIZERS,
    DualAveraging,
    load_shared_state_dict,
    make_optimizer,
    progress_lr_decay,
)
from torchrl_mirror.training import (
    ConfigError,
    EvalCurve,
    RunFolder,
    Tracker,
    WorkerError,
    WorkerPool,
    changed_settings,
    check,
    check_common,
    check_same_env,
    configured_actor,
    env_options,
    evaluation_seed,
    hydra_main,
    load_checkpoint,
    logger_options,
    make_evaluator,
    make_ray_collector,
    parameter_checksum,
    save_checkpoint,
    training_env_options,
)

VARIANTS = {"a3c": "a3c", "dual_averaging": "fix"}  # recipe name → DualAveraging mode
RUN_AS_SCRIPT = __name__ == "__main__"


def importable_recipe():
    """This recipe as a module that spawned worker processes can import, or None when
    they can find it already. A plain run has this script as ``__main__``, which spawn
    children re-run; a sweep's job on a joblib or Ray worker process does not (its
    ``__main__`` is the launcher's), so it imports this file as the module ``train``,
    with its folder on ``sys.path``, which spawn hands on to the children."""
    main = sys.modules.get("__main__")
    if not RUN_AS_SCRIPT or getattr(main, "train", None) is train:
        return None
    folder = str(Path(__file__).resolve().parent)
    if folder not in sys.path:
        sys.path.insert(0, folder)
    import train as recipe  # this file, under an importable name

    return recipe


def check_config(cfg: DictConfig) -> None:
    """Every setting that can be checked before any work, with a message naming it."""
    check_common(cfg, batch_key=None)
    check(cfg.backend in ("hogwild", "ray"), "backend", f"hogwild or ray, got {cfg.backend!r}")
    check(cfg.backend != "ray" or importlib.util.find_spec("ray") is not None, "backend",
          "ray is not installed (pip install 'torchrl-mirror[ray]')")
    check(cfg.device != "cuda", "device",
          "the A3C workers share CPU memory and run on the CPU; use device=cpu or auto")
    check(isinstance(cfg.workers, int) and cfg.workers >= 1, "workers",
          f"must be an integer ≥ 1, got {cfg.workers}")
    check(cfg.variant in VARIANTS, "variant", f"one of {sorted(VARIANTS)}, got {cfg.variant!r}")
    check(isinstance(cfg.collector.t_max, int) and cfg.collector.t_max >= 1, "collector.t_max",
          f"must be an integer ≥ 1, got {cfg.collector.t_max}")
    check(cfg.collector.total_frames > 0, "collector.total_frames",
          f"must be > 0, got {cfg.collector.total_frames}")
    check(cfg.model.activation in ACTIVATIONS, "model.activation",
          f"one of {sorted(ACTIVATIONS)}, got {cfg.model.activation!r}")
    check(0 < cfg.loss.gamma <= 1, "loss.gamma", f"must be in (0, 1], got {cfg.loss.gamma}")
    check(cfg.loss.estimator in ("nstep", "gae"), "loss.estimator",
          f"nstep or gae, got {cfg.loss.estimator!r}")
    check(0 <= cfg.loss.gae_lambda <= 1, "loss.gae_lambda",
          f"must be in [0, 1], got {cfg.loss.gae_lambda}")
    check(cfg.variant != "a3c" or cfg.loss.entropy_coeff > 0, "loss.entropy_coeff",
          f"must be > 0, got {cfg.loss.entropy_coeff}")
    check(cfg.optim.lr_schedule in LR_SCHEDULES, "optim.lr_schedule",
          f"one of {list(LR_SCHEDULES)}, got {cfg.optim.lr_schedule!r}")
    check(cfg.optim.name in OPTIMIZERS, "optim.name", f"one of {OPTIMIZERS}, got "
          f"{cfg.optim.name!r}")
    for key in ("lr", "critic_lr", "eps", "max_grad_norm"):
        check(cfg.optim[key] > 0, f"optim.{key}", f"must be > 0, got {cfg.optim[key]}")
    check(cfg.dual_averaging.inner_steps >= 1, "dual_averaging.inner_steps",
          f"must be ≥ 1, got {cfg.dual_averaging.inner_steps}")
    scale = cfg.dual_averaging.scale
    check(isinstance(scale, (int, float)) and not isinstance(scale, bool) and scale > 0,
          "dual_averaging.scale", f"must be a number > 0, got {scale!r}")
    try:
        StepSizeSchedule(cfg.dual_averaging.schedule, scale)
    except ValueError as err:
        raise ConfigError(f"dual_averaging.schedule: {err}") from None


def build_models(cfg: DictConfig):
    """The actor and critic (CPU), from the env's specs."""
    probe = make_env(cfg.env.id, 1, **env_options(cfg))
    obs_dim = probe.observation_spec["observation"].shape[-1]
    actor = configured_actor(cfg, obs_dim, probe.action_spec_unbatched)
    critic = make_critic(obs_dim, cfg.model.critic_hidden, cfg.model.activation)
    probe.close()
    return actor, critic


class Learner:
    """One worker's (or the Ray learner's) update: returns → DA step → critic step.

    ``progress()`` is the run's share of frames done over all workers: both learning
    rates follow ``optim.lr_schedule`` over it (linear: to 0 at the last frame, as in the
    A3C paper)."""

    def __init__(self, cfg: DictConfig, actor, critic, actor_optim, critic_optim,
                 progress: Callable[[], float]) -> None:
        self.cfg = cfg
        self.lr_decays = [progress_lr_decay(opt, progress, cfg.optim.lr_schedule)
                          for opt in (actor_optim, critic_optim)]
        beta = cfg.loss.entropy_coeff if cfg.variant == "a3c" else 1.0  # fix: set per step
        self.entropy = ConditionalEntropyLoss(actor, coeff=beta)
        self.dual_averaging = DualAveraging(
            SurrogateLoss(actor, normalize_advantage=False), self.entropy,
            mode=VARIANTS[cfg.variant], inner_steps=cfg.dual_averaging.inner_steps,
            schedule=StepSizeSchedule(cfg.dual_averaging.schedule, cfg.dual_averaging.scale),
            optimizer=actor_optim, max_grad_norm=cfg.optim.max_grad_norm,
        )
        lmbda = 1.0 if cfg.loss.estimator == "nstep" else cfg.loss.gae_lambda
        self.returns = GAE(gamma=cfg.loss.gamma, lmbda=lmbda, value_network=critic)
        self.critic, self.critic_loss, self.critic_optim = critic, CriticLoss(critic), critic_optim

    def update(self, batch, step: int) -> dict:
        """One update from a rollout. ``step`` is the dual-averaging k of this update,
        counted over all workers (the schedule's η_k)."""
        da = self.dual_averaging
        soft = self.cfg.variant == "dual_averaging" and self.cfg.dual_averaging.soft_returns
        if soft:  # the regularized reward r − α log π(a|s), α = 1/η_k of this step
            alpha = 1.0 / da.schedule(step)
            reward = batch["next", "reward"]
            log_prob = batch["action_log_prob"].reshape(reward.shape)
            batch["next", "reward"] = reward - alpha * log_prob
        with torch.no_grad():
            self.returns(batch)  # "advantage", "value_target" (the soft value if soft)
            if soft:
                # The critic learns the soft value, which includes the current state's
                # −α log π. The policy's advantage must not: the entropy loss already
                # adds α∇H(π(·|s_t)) = E_a[∇log π · (−α log π)]. Adding α log π(a_t|s_t)
                # back leaves the future states' entropy only.
                batch["advantage"] = batch["advantage"] + alpha * log_prob
        info = da.step(batch, step=step)
        loss = self.critic_loss(batch)["loss_critic"]
        self.critic_optim.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.critic.parameters(), self.cfg.optim.max_grad_norm)
        self.critic_optim.step()
        for decay in self.lr_decays:  # the rate of the next update, at the frames now
            decay.step()
        return {"policy_entropy": float(info["policy_entropy"]),
                "entropy_coeff": float(info["entropy_coeff"]), "critic_loss": loss.item()}


class SharedCounters:
    """Per-worker slots in shared memory, written only by their worker and without locks:
    a worker killed mid-write cannot leave a lock held (a lock in shared memory stays
    taken when its holder dies, and would hang everyone who reads the counter)."""

    def __init__(self, n_workers: int, frames: int = 0, updates: list[int] | None = None):
        self.frames = mp.RawArray("q", n_workers)
        self.updates = mp.RawArray("q", updates or [0] * n_workers)
        self.episode_return = mp.RawArray("d", [float("nan")] * n_workers)
        self.entropy_coeff = mp.RawArray("d", [float("nan")] * n_workers)
        self.frames[0] = frames  # the frames before a resume, counted once

    def total_frames(self) -> int:
        return sum(self.frames)

    def total_updates(self) -> int:
        return sum(self.updates)


def worker(rank, control, cfg_dict, actor, critic, actor_optim, critic_optim,
           counters: SharedCounters) -> None:
    """A Hogwild worker: its own env and collector over the shared actor."""
    cfg = OmegaConf.create(cfg_dict)
    torch.set_num_threads(1)
    seed = cfg.seed * 1000 + rank + 1 + counters.total_frames()  # a resume does not replay
    torch.manual_seed(seed)
    env = make_env(cfg.env.id, cfg.env.num_envs, seed=seed, **training_env_options(cfg))
    learner = Learner(cfg, actor, critic, actor_optim, critic_optim,
                      progress=lambda: counters.total_frames() / cfg.collector.total_frames)
    collector = Collector(env, actor, frames_per_batch=cfg.collector.t_max * cfg.env.num_envs,
                          total_frames=-1, auto_register_policy_transforms=False,
                          track_traj_ids=False)
    if not control.checkpoint():  # built: wait for the parent's start
        return
    for batch in collector:
        if counters.total_frames() >= cfg.collector.total_frames:
            break
        info = learner.update(batch, step=counters.total_updates() + 1)
        counters.frames[rank] += batch.numel()
        counters.updates[rank] += 1
        counters.entropy_coeff[rank] = info["entropy_coeff"]
        done = batch["next", "done"].squeeze(-1)
        if done.any():
            counters.episode_return[rank] = batch["next", "episode_reward"][done].mean().item()
        if not control.checkpoint():
            break
    collector.shutdown()


def save_state(run, cfg, frames, curve, iterations, actor, critic, actor_optim,
               critic_optim, code_version: str) -> Path:
    """The run's checkpoint at ``frames``: models, optimizer statistics, DA step counts,
    and ``code_version``, the commit the run started on (its summary.json's)."""
    return save_checkpoint(run.checkpoints / f"frames_{frames:010d}.pt", {
        "frames": frames, "eval_curve": curve.points, "iterations": iterations,
        "actor": actor.state_dict(), "critic": critic.state_dict(),
        "actor_optimizer": actor_optim.state_dict(),
        "critic_optimizer": critic_optim.state_dict(), "config": OmegaConf.to_container(cfg),
        "code_version": code_version,
    })


def end_stopped_run(stop, checkpoint, frames, error: str | None = None) -> NoReturn:
    """Stop every worker, write a checkpoint, say why in one line and exit: status 1 for
    a failure, 130 for Ctrl-C. ``frames()`` is read once the workers have stopped, so
    the line gives the checkpoint's count."""
    stop()
    path = checkpoint()
    frames = frames()
    if error is not None:
        print(f"error: {error}; checkpoint {path}", file=sys.stderr)
        raise SystemExit(1)
    print(f"interrupted at {frames} frames; every worker stopped; resume with "
          f"checkpoint.resume={path}", file=sys.stderr)
    raise SystemExit(130)


def train(cfg: DictConfig, run: RunFolder) -> dict:
    recipe = importable_recipe()
    if recipe is not None:  # a launcher's worker process: run the importable copy
        return recipe.train(cfg, run)
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    actor, critic = build_models(cfg)
    evaluate = make_evaluator(actor, cfg.env.id, cfg.eval.episodes, cfg.eval.max_steps,
                              seed=evaluation_seed(cfg.seed, cfg.eval.episodes),  # finite: exact ρ
                              policy=cfg.eval.policy, **env_options(cfg))

    # shared parameters and shared optimizer statistics
    actor.share_memory()
    critic.share_memory()
    actor_optim = make_optimizer(cfg.optim.name, actor.parameters(), cfg.optim.lr,
                                 cfg.optim.eps)
    critic_optim = make_optimizer(cfg.optim.name, critic.parameters(), cfg.optim.critic_lr,
                                  cfg.optim.eps)
    start_frames, curve, iterations, resumed_from = 0, EvalCurve(), [0] * cfg.workers, None
    if cfg.checkpoint.resume is not None:
        state = load_checkpoint(cfg.checkpoint.resume)
        check_same_env(state, cfg)
        changed_settings(state, cfg)  # one line each; this run's settings are the ones used
        with torch.no_grad():
            for module, key in ((actor, "actor"), (critic, "critic")):
                for p, v in zip(module.state_dict().values(), state[key].values(),
                                strict=True):
                    p.copy_(v)  # in place: the tensors stay in shared memory
        load_shared_state_dict(actor_optim, state["actor_optimizer"])
        load_shared_state_dict(critic_optim, state["critic_optimizer"])
        start_frames = state["frames"]
        curve = EvalCurve([tuple(point) for point in state["eval_curve"]])
        total_updates = sum(state["iterations"])  # k goes on from the global count
        iterations = [total_updates] + [0] * (cfg.workers - 1)
        resumed_from = {"frames": start_frames, "updates": total_updates,
                        "actor_checksum": parameter_checksum(actor),
                        "code_version": state.get("code_version")}  # the code before
        check(start_frames < cfg.collector.total_frames, "collector.total_frames",
              f"the checkpoint is already at {start_frames} frames")

    counters = SharedCounters(cfg.workers, start_frames, iterations)

    def checkpoint() -> Path:
        return save_state(run, cfg, counters.total_frames(), curve, list(counters.updates),
                          actor, critic, actor_optim, critic_optim,
                          tracker.code_version)  # called once the tracker below exists

    if cfg.backend == "ray":
        return train_ray(cfg, run, actor, critic, actor_optim, critic_optim, evaluate,
                         start_frames, curve, resumed_from, sum(iterations))

    pool = WorkerPool(worker, cfg.workers, args=(
        OmegaConf.to_container(cfg), actor, critic, actor_optim, critic_optim, counters))
    tracker = Tracker(run, algorithm=f"a3c ({cfg.variant})", env_id=cfg.env.id,
                      total_frames=cfg.collector.total_frames,
                      evaluate=evaluate,
                      eval_interval=cfg.eval.interval_frames,
                      **logger_options(cfg), frames=start_frames, curve=curve)
    last_checkpoint = start_frames
    try:
        pool.start(paused=True)
        run.write_json("workers.json", {"pids": pool.pids})
        pool.wait_until_paused()  # every worker built its env and collector
        tracker.start()
        pool.resume()
        while True:
            pool.raise_if_failed(timeout=0.2)  # wakes at once if a worker dies
            frames = counters.total_frames()
            finished = frames >= cfg.collector.total_frames or pool.all_finished()
            interval = cfg.checkpoint.interval_frames
            due_checkpoint = interval and frames - last_checkpoint >= interval
            returns = [r for r in counters.episode_return if r == r]
            postfix = {"train_return": sum(returns) / len(returns)} if returns else {}
            if frames >= tracker.next_eval or finished or due_checkpoint:
                with pool.paused():
                    tracker.update(counters.total_frames() - tracker.frames, **postfix)
                    coeffs = [c for c in counters.entropy_coeff if c == c]
                    tracker.log({"frames_per_s": tracker.fps,
                                 **({"entropy_coeff": coeffs[0]} if coeffs else {})})
                    if due_checkpoint:
                        checkpoint()
                        last_checkpoint = counters.total_frames()
            else:
                tracker.update(frames - tracker.frames, **postfix)
            if finished:
                break
    except (WorkerError, TimeoutError) as err:
        end_stopped_run(pool.stop, checkpoint, counters.total_frames, error=str(err))
    except KeyboardInterrupt:
        end_stopped_run(pool.stop, checkpoint, counters.total_frames)
    pool.stop()
    summary = tracker.finish(title=f"A3C ({cfg.variant}, {cfg.workers} workers) on {cfg.env.id}",
                             workers=cfg.workers, backend=cfg.backend,
                             updates=counters.total_updates(),
                             updates_per_worker=list(counters.updates),
                             entropy_coeff_per_worker=list(counters.entropy_coeff),
                             resumed_from=resumed_from)
    checkpoint()  # after the final evaluation, so the checkpoint's curve has it
    print(f"final eval return {summary['final_eval_return']:.1f} "
          f"(best {summary['best_eval_return']:.1f}) after {summary['frames']} frames; "
          f"run folder {run.path}")
    return summary


def train_ray(cfg, run, actor, critic, actor_optim, critic_optim, evaluate, start_frames,
              curve, resumed_from, start_updates) -> dict:
    """TorchRL's Ray collector (asynchronous: each batch from the weights a worker had)
    feeding one learner, which pushes its weights back after every update. A failing
    collector or Ctrl-C ends the run with a checkpoint, as with the Hogwild workers."""
    collector = make_ray_collector(
        partial(make_env, cfg.env.id, cfg.env.num_envs, **training_env_options(cfg)),
        actor,
        num_collectors=cfg.workers, sync=False,
        frames_per_batch=cfg.collector.t_max * cfg.env.num_envs,
        total_frames=cfg.collector.total_frames - start_frames,
        seed=cfg.seed + start_frames,  # workers seeded apart (A3C runs on the CPU)
    )
    tracker = None  # the learner's progress reads the tracker's frames once it exists
    learner = Learner(cfg, actor, critic, actor_optim, critic_optim,
                      progress=lambda: (tracker.frames if tracker else start_frames)
                      / cfg.collector.total_frames)
    updates = start_updates  # k of the dual averaging, on from the checkpoint's
    tracker = Tracker(run, algorithm=f"a3c ({cfg.variant}, ray)", env_id=cfg.env.id,
                      total_frames=cfg.collector.total_frames, evaluate=evaluate,
                      eval_interval=cfg.eval.interval_frames,
                      **logger_options(cfg), frames=start_frames, curve=curve)

    def checkpoint() -> Path:
        return save_state(run, cfg, tracker.frames, tracker.curve,
                          [updates], actor, critic, actor_optim,
                          critic_optim, tracker.code_version)

    tracker.start()
    last_checkpoint = start_frames
    try:
        for batch in collector:
            updates += 1
            learner.update(batch, step=updates)
            collector.update_policy_weights_()
            tracker.update(batch.numel())
            interval = cfg.checkpoint.interval_frames
            if interval and tracker.frames - last_checkpoint >= interval:
                checkpoint()
                last_checkpoint = tracker.frames
    except KeyboardInterrupt:
        end_stopped_run(collector.shutdown, checkpoint, lambda: tracker.frames)
    except Exception as err:  # a Ray actor died or raised: report it, keep the model
        end_stopped_run(collector.shutdown, checkpoint, lambda: tracker.frames,
                        error=f"a Ray worker failed: {type(err).__name__}: {str(err)[:300]}")
    collector.shutdown()
    summary = tracker.finish(title=f"A3C ({cfg.variant}, Ray, {cfg.workers} workers) on "
                                   f"{cfg.env.id}", workers=cfg.workers, backend="ray",
                             updates=updates,
                             resumed_from=resumed_from)
    checkpoint()
    return summary


if __name__ == "__main__":
    hydra_main(Path(__file__).parent, "config", check_config, train)
