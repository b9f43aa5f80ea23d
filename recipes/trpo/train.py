"""TRPO: mirror descent with the conditional divergence D_C (report §4, eqs. 42-43).

Each iteration collects ``collector.frames_per_batch`` frames with the current policy,
estimates advantages with TorchRL's GAE, takes one trust-region step (natural gradient by
conjugate gradient, β = √(2δ / sᵀFs), backtracking line search that keeps the mean KL
within δ), and fits the value network. ``loss.kl_direction`` chooses which KL is bounded:
``forward`` KL(π_old‖π) as in the TRPO paper, ``reverse`` KL(π‖π_old) as in the unified
view (the report's experiment compares them).

    python recipes/trpo/train.py                                  # CartPole-v1
    python recipes/trpo/train.py --config-name config_pendulum    # Gaussian policy
    python recipes/trpo/train.py --config-name config_atari       # the report's Breakout setup
    python recipes/trpo/train.py --config-name config_atari env=breakout  # on gymnasium
    python recipes/trpo/train.py checkpoint.resume=outputs/trpo/<run>/checkpoints

Writes config.yaml, summary.json, learning_curve.png, the logger's files and
checkpoints/ to the run folder (hydra.run.dir=DIR to choose it).
"""

from __future__ import annotations

import importlib.util
from functools import partial
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf
from torchrl.collectors import Collector
from torchrl.objectives.value import GAE

from torchrl_mirror.envs import VineSampler, make_env
from torchrl_mirror.models import ACTIVATIONS, make_critic
from torchrl_mirror.objectives import ConditionalDivergenceLoss, CriticLoss, SurrogateLoss
from torchrl_mirror.optim import KL_SCHEDULES, MaxKLSchedule, MirrorDescent, load_optimizer_state
from torchrl_mirror.training import (
    EvalCurve,
    InterleavedCollector,
    RunFolder,
    Tracker,
    changed_settings,
    check,
    check_common,
    check_same_env,
    configured_actor,
    env_options,
    evaluation_seed,
    fit_critic,
    hydra_jobs_side_by_side,
    hydra_main,
    load_checkpoint,
    load_runtime_state,
    logger_options,
    make_env_groups,
    make_evaluator,
    make_ray_collector,
    parameter_checksum,
    resolve_device,
    resumed_update_threads,
    rng_state,
    runtime_state,
    save_checkpoint,
    saved_runtime,
    torch_threads,
    training_env_options,
    update_threads,
)


def check_config(cfg: DictConfig) -> None:
    """Every setting that can be checked before any work, with a message naming it."""
    check_common(cfg)
    check(cfg.sampling in ("single_path", "vine"), "sampling",
          f"single_path or vine, got {cfg.sampling!r}")
    check(cfg.sampling != "vine" or cfg.env.backend == "gymnasium", "sampling",
          "vine restores single emulators: it needs env.backend=gymnasium (env=breakout "
          "on Breakout)")
    if cfg.sampling == "vine":
        for key in ("n_states", "rollout_length", "stride"):
            check(isinstance(cfg.vine[key], int) and cfg.vine[key] >= 1, f"vine.{key}",
                  f"must be an integer ≥ 1, got {cfg.vine[key]!r}")
    check(cfg.collector.backend in ("local", "ray"), "collector.backend",
          f"local or ray, got {cfg.collector.backend!r}")
    fpb = cfg.collector.frames_per_batch
    if cfg.collector.backend == "ray":
        check(importlib.util.find_spec("ray") is not None, "collector.backend",
              "ray is not installed (pip install 'torchrl-mirror[ray]')")
        check(cfg.sampling == "single_path", "collector.backend", "ray needs sampling=single_path")
        check(cfg.collector.num_collectors >= 1, "collector.num_collectors",
              f"must be ≥ 1, got {cfg.collector.num_collectors}")
        per_worker = cfg.env.num_envs * cfg.collector.num_collectors
        check(fpb % per_worker == 0, "collector.frames_per_batch",
              f"must be a multiple of env.num_envs × collector.num_collectors = {per_worker}")
    interleave = cfg.collector.get("interleave", 1)
    check(isinstance(interleave, int) and not isinstance(interleave, bool) and interleave >= 1,
          "collector.interleave", f"must be an integer ≥ 1, got {interleave!r}")
    if interleave > 1:
        check(cfg.collector.backend == "local" and cfg.sampling == "single_path",
              "collector.interleave", "needs collector.backend=local and sampling=single_path")
        check(cfg.env.num_envs % interleave == 0, "collector.interleave",
              f"must divide env.num_envs={cfg.env.num_envs}, got {interleave}")
    check(cfg.model.activation in ACTIVATIONS, "model.activation",
          f"one of {sorted(ACTIVATIONS)}, got {cfg.model.activation!r}")
    check(0 < cfg.loss.gamma <= 1, "loss.gamma", f"must be in (0, 1], got {cfg.loss.gamma}")
    check(0 <= cfg.loss.gae_lambda <= 1, "loss.gae_lambda",
          f"must be in [0, 1], got {cfg.loss.gae_lambda}")
    check(cfg.loss.kl_direction in ("forward", "reverse"), "loss.kl_direction",
          f"forward or reverse, got {cfg.loss.kl_direction!r}")
    for key in ("max_kl", "cg_iterations", "max_backtracks", "fisher_stride", "critic_lr",
                "critic_epochs", "critic_minibatch"):
        check(cfg.optim[key] > 0, f"optim.{key}", f"must be > 0, got {cfg.optim[key]}")
    schedule = cfg.optim.get("max_kl_schedule", "constant")
    check(schedule in KL_SCHEDULES, "optim.max_kl_schedule",
          f"one of {list(KL_SCHEDULES)}, got {schedule!r}")
    final = cfg.optim.get("max_kl_final")
    check(schedule != "linear" or (isinstance(final, (int, float)) and final > 0),
          "optim.max_kl_final", f"must be > 0 with max_kl_schedule=linear, got {final!r}")
    check(cfg.optim.cg_damping >= 0, "optim.cg_damping", f"must be ≥ 0, got {cfg.optim.cg_damping}")
    check(0 < cfg.optim.backtrack_ratio < 1, "optim.backtrack_ratio",
          f"must be in (0, 1), got {cfg.optim.backtrack_ratio}")


def train(cfg: DictConfig, run: RunFolder) -> dict:
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)  # the collection's; the update's below
    update_pool = update_threads(cfg.get("update_threads"), threads=cfg.threads,
                                 side_by_side=hydra_jobs_side_by_side())
    device = resolve_device(cfg.device)

    # 1. environments: training copies (in collector.interleave groups, stepped in turn),
    #    and separate evaluation copies seeded 10000 + episodes · seed
    env_groups = make_env_groups(make_env, cfg.env.id, cfg.env.num_envs,
                                 groups=cfg.collector.get("interleave", 1), seed=cfg.seed,
                                 device=device, **training_env_options(cfg))
    env = env_groups[0]
    obs_dim = env.observation_spec["observation"].shape[-1]

    # 2. policy and value networks
    actor = configured_actor(cfg, obs_dim, env.action_spec_unbatched).to(device)
    critic = make_critic(obs_dim, cfg.model.critic_hidden, cfg.model.activation).to(device)

    # 3. losses: GAE advantages, the surrogate (eq. 43), D_C in the chosen direction, critic
    gae = GAE(gamma=cfg.loss.gamma, lmbda=cfg.loss.gae_lambda, value_network=critic)
    surrogate = SurrogateLoss(actor, normalize_advantage=cfg.loss.normalize_advantage)
    divergence = ConditionalDivergenceLoss(actor, direction=cfg.loss.kl_direction)
    critic_loss = CriticLoss(critic)

    # 4. optimizers: mirror descent in trust-region mode for the policy, Adam for the critic
    trpo = MirrorDescent(
        surrogate, divergence, mode="trust_region", max_kl=cfg.optim.max_kl,
        cg_iterations=cfg.optim.cg_iterations, cg_damping=cfg.optim.cg_damping,
        fisher_stride=cfg.optim.get("fisher_stride", 1),
        backtrack_ratio=cfg.optim.backtrack_ratio, max_backtracks=cfg.optim.max_backtracks,
    )
    max_kl = MaxKLSchedule(cfg.optim.max_kl, cfg.optim.get("max_kl_final"),
                           cfg.optim.get("max_kl_schedule", "constant"))  # δ(frames / total)
    critic_optim = torch.optim.Adam(critic.parameters(), lr=cfg.optim.critic_lr, fused=True)

    # 5. resume: parameters, optimizer states, counters and evaluation curve now; the
    #    collection's, the evaluation's and the RNG state once they are built (step 7)
    frames, iteration, curve, resumed_from, behaviour, state = 0, 0, EvalCurve(), None, [], None
    if cfg.checkpoint.resume is not None:
        state = load_checkpoint(cfg.checkpoint.resume)
        check_same_env(state, cfg)
        changed_settings(state, cfg)  # one line each; this run's settings are the ones used
        update_pool = resumed_update_threads(cfg.get("update_threads"), update_pool,
                                             state.get("update_threads"))  # auto: the saved
        actor.load_state_dict(state["actor"])
        critic.load_state_dict(state["critic"])
        load_optimizer_state(critic_optim, state["critic_optimizer"])
        trpo.load_state_dict(state["mirror_descent"])
        frames, iteration = state["frames"], state["iteration"]
        curve = EvalCurve([tuple(point) for point in state["eval_curve"]])
        behaviour = state.get("behaviour", [])
        resumed_from = {"frames": frames, "iteration": iteration,
                        "actor_checksum": parameter_checksum(actor),
                        "code_version": state.get("code_version")}  # the code before
        check(frames < cfg.collector.total_frames, "collector.total_frames",
              f"the checkpoint is already at {frames} frames")

    def checkpoint(runtime: dict) -> None:
        save_checkpoint(run.checkpoints / f"iteration_{iteration:06d}.pt", {
            "frames": frames, "iteration": iteration, "eval_curve": curve.points,
            "behaviour": behaviour,
            "actor": actor.state_dict(), "critic": critic.state_dict(),
            "critic_optimizer": critic_optim.state_dict(),
            "mirror_descent": trpo.state_dict(),
            "runtime": runtime,  # envs, pending observations, RNG: an exact resume
            "config": OmegaConf.to_container(cfg),
            "update_threads": update_pool,  # the count its sums depend on
            "code_version": tracker.code_version,  # the commit this run started on
        })

    # 6. sampling (single path: TorchRL's collector; vine: rollout set + branches), and
    #    the run's tracker: progress bar, logger, evaluation (exact ρ on finite/... ids)
    if cfg.sampling == "vine":
        vine = VineSampler(cfg.env.id, actor, n_states=cfg.vine.n_states,
                           rollout_length=cfg.vine.rollout_length, stride=cfg.vine.stride,
                           gamma=cfg.loss.gamma, seed=cfg.seed, device=device,
                           grayscale=cfg.env.grayscale)  # the gymnasium backend's frames

        def vine_batches():
            while frames < cfg.collector.total_frames:
                yield vine.sample()

        collector = None
        batches = vine_batches()
    elif cfg.collector.backend == "ray":
        # TorchRL's own distributed collector: sync=True, so every batch comes from the
        # weights of the last step (on-policy); the workers' logs stay out of the way.
        collector = make_ray_collector(
            partial(make_env, cfg.env.id, cfg.env.num_envs, **training_env_options(cfg)),
            actor,
            num_collectors=cfg.collector.num_collectors, sync=True,
            frames_per_batch=cfg.collector.frames_per_batch,
            total_frames=cfg.collector.total_frames - frames,
            seed=cfg.seed + frames, device=device,  # workers seeded apart, resumes too
        )
        batches = iter(collector)
    elif len(env_groups) > 1:  # one group's emulators run while the policy acts on the next
        collector = InterleavedCollector(
            env_groups, actor, frames_per_batch=cfg.collector.frames_per_batch,
            total_frames=cfg.collector.total_frames - frames)
        batches = iter(collector)
    else:
        collector = Collector(
            env, actor, frames_per_batch=cfg.collector.frames_per_batch,
            total_frames=cfg.collector.total_frames - frames, device=device,
            auto_register_policy_transforms=False, track_traj_ids=False,
        )
        batches = iter(collector)
    evaluate = make_evaluator(actor, cfg.env.id, cfg.eval.episodes, cfg.eval.max_steps,
                              seed=evaluation_seed(cfg.seed, cfg.eval.episodes), device=device,
                              policy=cfg.eval.policy, **env_options(cfg))
    tracker = Tracker(
        run, algorithm=f"trpo ({cfg.loss.kl_direction} KL"
        + (", vine)" if cfg.sampling == "vine" else ")"),
        env_id=cfg.env.id, total_frames=cfg.collector.total_frames, evaluate=evaluate,
        eval_interval=cfg.eval.interval_frames, **logger_options(cfg),
        frames=frames, curve=curve,
    )

    # 7. the run's runtime state: what the next batch and evaluation depend on (the Ray
    #    workers' envs live in their processes and are left out)
    local = collector if cfg.collector.backend == "local" else None
    sampler = vine if cfg.sampling == "vine" else None

    def runtime() -> dict:
        return runtime_state(collector=local, sampler=sampler, evaluator=evaluate)

    if state is not None:
        load_runtime_state(saved_runtime(state), collector=local,
                           sampler=sampler, evaluator=evaluate)  # the RNG last
        if cfg.collector.backend == "ray":
            print("resume: the Ray workers start new episodes (their envs are not in the "
                  "checkpoint)")
    tracker.start()

    # 8. the loop: collect → GAE → trust-region step → critic fit → evaluate → checkpoint
    for batch in batches:
        new_frames = vine.last_frames if cfg.sampling == "vine" else batch.numel()
        iteration += 1
        with torch_threads(update_pool):  # the emulators wait: every core can serve it
            if cfg.sampling == "single_path":
                with torch.no_grad():
                    gae(batch)  # writes "advantage" and "value_target"
            flat = batch.reshape(-1)  # after GAE: the critic's minibatches carry its targets
            trpo.config.max_kl = max_kl(frames / cfg.collector.total_frames)
            info = trpo.step(batch)  # vine: the all-actions surrogate on advantage_per_action
            if cfg.collector.backend == "ray":
                collector.update_policy_weights_()
            if cfg.sampling == "single_path":
                fit_critic(critic_loss, critic_optim, flat, cfg.optim.critic_epochs,
                           cfg.optim.critic_minibatch)
        # what the policy does: its mean entropy and the share of each action in the batch
        with torch.no_grad():
            entropy = surrogate.current_dist(flat).entropy().mean().item()
        action = flat["action"]
        shares = (action.float().mean(0) if action.ndim > 1 and action.shape[-1] > 1
                  and not action.is_floating_point() else None)
        behaviour.append({"frames": frames + new_frames, "policy_entropy": entropy,
                          "action_shares": shares.tolist() if shares is not None else None})
        done = batch["next", "done"].squeeze(-1) if "next" in batch.keys() else None  # noqa: SIM118
        postfix = {"kl": float(info["kl"])}
        if done is not None and done.any():
            postfix["train_return"] = batch["next", "episode_reward"][done].mean().item()
        tracker.update(new_frames, **postfix)  # evaluates when due
        frames = tracker.frames
        tracker.log({key: float(info[key]) for key in
                     ("kl", "surrogate_after", "backtracks", "accepted", "cg_residual")}
                    | {"policy_entropy": entropy, "max_kl": trpo.config.max_kl})
        if cfg.checkpoint.interval and iteration % cfg.checkpoint.interval == 0:
            checkpoint(runtime())
    final_runtime = runtime()  # before shutdown closes the envs
    if collector is not None:
        collector.shutdown()

    # 9. summary.json (after the last evaluation) and the learning curve, then the
    #    final checkpoint, whose curve then has that evaluation
    summary = tracker.finish(
        title=f"TRPO ({cfg.loss.kl_direction} KL) on {cfg.env.id}",
        resumed_from=resumed_from,
        threads={"collection": cfg.threads, "update": update_pool},  # as resolved here
        behaviour=behaviour,  # per iteration: policy entropy, share of each action
    )
    final_runtime |= {"evaluator": evaluate.state_dict(), "rng": rng_state()}  # after it
    checkpoint(final_runtime)
    print(f"final eval return {summary['final_eval_return']:.1f} "
          f"(best {summary['best_eval_return']:.1f}) after {frames} frames; "
          f"run folder {run.path}")
    return summary


if __name__ == "__main__":
    hydra_main(Path(__file__).parent, "config", check_config, train)
