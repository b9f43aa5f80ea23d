"""MDPO: mirror descent with the conditional divergence D_C as a penalty (report eq. 24).

Each iteration k of K collects ``collector.frames_per_batch`` frames with the current
policy π_k, estimates advantages with TorchRL's GAE, and takes ``optim.epochs`` passes of
minibatch Adam steps on

    −surrogate(π) + (1/t_k) · D_C(π ‖ π_k),

the proximal (penalized) mirror-descent step of Tomar, Shani, Efroni & Ghavamzadeh
(2020), with their annealed step size t_k = t_0 (1 − (k−1)/K) (``step_size.schedule``).
Then it fits the value network, as TRPO does. ``loss.kl_direction`` chooses the
penalty: ``forward`` KL(π_k‖π), TRPO's direction (the default: stable on more seeds, see
docs/mdpo.md), or ``reverse`` KL(π‖π_k), on-policy MDPO's and the unified view's D_C.

    python recipes/mdpo/train.py                                  # CartPole-v1
    python recipes/mdpo/train.py env=pendulum                     # Gaussian policy
    python recipes/mdpo/train.py -m loss.kl_direction=reverse,forward seed=0,1,2
    python recipes/mdpo/train.py checkpoint.resume=outputs/mdpo/<run>/checkpoints

Writes config.yaml, summary.json, learning_curve.png, the logger's files and
checkpoints/ to the run folder (hydra.run.dir=DIR to choose it).
"""

from __future__ import annotations

from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf
from torchrl.collectors import Collector
from torchrl.objectives.value import GAE

from torchrl_mirror.envs import NORMALIZE_MODES, make_env
from torchrl_mirror.models import ACTIVATIONS, SCALES, make_critic
from torchrl_mirror.objectives import ConditionalDivergenceLoss, CriticLoss, SurrogateLoss
from torchrl_mirror.optim import (
    LR_SCHEDULES,
    STEP_SIZE_KINDS,
    MirrorDescent,
    ProximalStepSize,
    load_optimizer_state,
    progress_lr_decay,
)
from torchrl_mirror.training import (
    EvalCurve,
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
    make_evaluator,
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
    check(cfg.model.activation in ACTIVATIONS, "model.activation",
          f"one of {sorted(ACTIVATIONS)}, got {cfg.model.activation!r}")
    check(cfg.model.scale in SCALES, "model.scale",
          f"one of {list(SCALES)}, got {cfg.model.scale!r}")
    check(0 < cfg.loss.gamma <= 1, "loss.gamma", f"must be in (0, 1], got {cfg.loss.gamma}")
    check(0 <= cfg.loss.gae_lambda <= 1, "loss.gae_lambda",
          f"must be in [0, 1], got {cfg.loss.gae_lambda}")
    check(cfg.env.normalize in NORMALIZE_MODES, "env.normalize",
          f"one of {list(NORMALIZE_MODES)}, got {cfg.env.normalize!r}")
    check(cfg.loss.kl_direction in ("forward", "reverse"), "loss.kl_direction",
          f"forward or reverse, got {cfg.loss.kl_direction!r}")
    check(cfg.step_size.schedule in STEP_SIZE_KINDS, "step_size.schedule",
          f"one of {list(STEP_SIZE_KINDS)}, got {cfg.step_size.schedule!r}")
    check(cfg.step_size.initial > 0, "step_size.initial",
          f"must be > 0, got {cfg.step_size.initial}")
    check(0 <= cfg.step_size.floor <= cfg.step_size.initial, "step_size.floor",
          f"must be in [0, step_size.initial = {cfg.step_size.initial}], "
          f"got {cfg.step_size.floor}")
    check(cfg.optim.lr_schedule in LR_SCHEDULES, "optim.lr_schedule",
          f"one of {list(LR_SCHEDULES)}, got {cfg.optim.lr_schedule!r}")
    for key in ("lr", "epochs", "minibatch", "critic_lr", "critic_epochs", "critic_minibatch"):
        check(cfg.optim[key] > 0, f"optim.{key}", f"must be > 0, got {cfg.optim[key]}")


def train(cfg: DictConfig, run: RunFolder) -> dict:
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)  # the collection's; the update's is update_pool
    update_pool = update_threads(cfg.get("update_threads"), threads=cfg.threads,
                                 side_by_side=hydra_jobs_side_by_side())
    device = resolve_device(cfg.device)

    # 1. environments: training copies, and separate evaluation copies (evaluation_seed)
    env = make_env(cfg.env.id, cfg.env.num_envs, seed=cfg.seed, device=device,
                   **training_env_options(cfg))
    obs_dim = env.observation_spec["observation"].shape[-1]

    # 2. policy and value networks
    actor = configured_actor(cfg, obs_dim, env.action_spec_unbatched).to(device)
    critic = make_critic(obs_dim, cfg.model.critic_hidden, cfg.model.activation).to(device)

    # 3. losses: GAE advantages, the surrogate (eq. 43), D_C as the penalty, the critic
    gae = GAE(gamma=cfg.loss.gamma, lmbda=cfg.loss.gae_lambda, value_network=critic)
    surrogate = SurrogateLoss(actor, normalize_advantage=cfg.loss.normalize_advantage)
    divergence = ConditionalDivergenceLoss(actor, direction=cfg.loss.kl_direction)
    critic_loss = CriticLoss(critic)

    # 4. optimizers: mirror descent in proximal mode for the policy (Adam inside), its
    #    step-size schedule t_k over the run's K iterations, Adam for the critic
    mdpo = MirrorDescent(surrogate, divergence, mode="proximal", lr=cfg.optim.lr,
                         epochs=cfg.optim.epochs, minibatch_size=cfg.optim.minibatch,
                         seed=cfg.seed)
    iterations = -(-cfg.collector.total_frames // cfg.collector.frames_per_batch)
    step_size = ProximalStepSize(iterations, initial=cfg.step_size.initial,
                                 kind=cfg.step_size.schedule, floor=cfg.step_size.floor)
    critic_optim = torch.optim.Adam(critic.parameters(), lr=cfg.optim.critic_lr)

    # 5. resume: parameters, optimizer states, counters and evaluation curve now; the
    #    collection's, the evaluation's and the RNG state once they are built (step 6)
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
        mdpo.load_state_dict(state["mirror_descent"])
        frames, iteration = state["frames"], state["iteration"]
        curve = EvalCurve([tuple(point) for point in state["eval_curve"]])
        behaviour = state["behaviour"]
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
            "mirror_descent": mdpo.state_dict(),
            "runtime": runtime,  # envs, pending observations, RNG: an exact resume
            "config": OmegaConf.to_container(cfg),
            "update_threads": update_pool,  # the count its sums depend on
            "code_version": tracker.code_version,  # the commit this run started on
        })

    # Adam's rates for the policy and the critic follow the run's frames
    # (optim.lr_schedule: constant, or linear to 0 as in A3C and CleanRL's PPO); set from
    # the frames done, so a resumed run goes on with the rate where it stopped
    lr_decays = [progress_lr_decay(optimizer, lambda: frames / cfg.collector.total_frames,
                                   cfg.optim.lr_schedule)
                 for optimizer in (mdpo.optimizer, critic_optim)]

    # 6. TorchRL's collector, the evaluation envs, and the run's tracker (progress bar,
    #    logger, evaluation); then the runtime state of a resumed run, the RNG last
    collector = Collector(
        env, actor, frames_per_batch=cfg.collector.frames_per_batch,
        total_frames=cfg.collector.total_frames - frames, device=device,
        auto_register_policy_transforms=False, track_traj_ids=False,
    )
    evaluate = make_evaluator(actor, cfg.env.id, cfg.eval.episodes, cfg.eval.max_steps,
                              seed=evaluation_seed(cfg.seed, cfg.eval.episodes), device=device,
                              policy=cfg.eval.policy, **env_options(cfg))
    tracker = Tracker(
        run, algorithm=f"mdpo ({cfg.loss.kl_direction} KL, {cfg.step_size.schedule} t_k)",
        env_id=cfg.env.id, total_frames=cfg.collector.total_frames, evaluate=evaluate,
        eval_interval=cfg.eval.interval_frames, **logger_options(cfg),
        frames=frames, curve=curve,
    )

    def runtime() -> dict:
        return runtime_state(collector=collector, evaluator=evaluate)

    if state is not None:
        load_runtime_state(saved_runtime(state), collector=collector, evaluator=evaluate)
    tracker.start()

    # 7. the loop: collect → GAE → penalty 1/t_k → proximal step → critic fit → evaluate
    for batch in collector:
        new_frames = batch.numel()
        iteration += 1
        with torch_threads(update_pool):  # the envs wait: every core can serve it
            with torch.no_grad():
                gae(batch)  # writes "advantage" and "value_target"
            flat = batch.reshape(-1)
            penalty = step_size.apply(divergence, iteration)
            info = mdpo.step(batch)
            fit_critic(critic_loss, critic_optim, flat, cfg.optim.critic_epochs,
                       cfg.optim.critic_minibatch)
        # what the policy does: its mean entropy and the share of each action in the batch
        with torch.no_grad():
            entropy = surrogate.current_dist(flat).entropy().mean().item()
        action = flat["action"]
        shares = (action.float().mean(0).tolist() if action.ndim > 1 and action.shape[-1] > 1
                  and not action.is_floating_point() else None)
        behaviour.append({"frames": frames + new_frames, "policy_entropy": entropy,
                          "action_shares": shares, "kl": float(info["kl"]),
                          "penalty": penalty})
        done = batch["next", "done"].squeeze(-1)
        postfix = {"kl": float(info["kl"])}
        if done.any():
            postfix["train_return"] = batch["next", "episode_reward"][done].mean().item()
        tracker.update(new_frames, **postfix)  # evaluates when due
        frames = tracker.frames
        tracker.log({key: float(info[key]) for key in ("kl", "surrogate_after", "loss")}
                    | {"policy_entropy": entropy, "penalty": penalty})
        for decay in lr_decays:  # the rates of the next iteration, at the frames now
            decay.step()
        if cfg.checkpoint.interval and iteration % cfg.checkpoint.interval == 0:
            checkpoint(runtime())
    final_runtime = runtime()  # before shutdown closes the envs
    collector.shutdown()

    # 8. summary.json (after the last evaluation) and the learning curve, then the
    #    final checkpoint, whose curve then has that evaluation
    summary = tracker.finish(
        title=f"MDPO ({cfg.loss.kl_direction} KL) on {cfg.env.id}",
        resumed_from=resumed_from,
        threads={"collection": cfg.threads, "update": update_pool},  # as resolved here
        behaviour=behaviour,  # per iteration: policy entropy, KL to π_k, penalty 1/t_k
    )
    final_runtime |= {"evaluator": evaluate.state_dict(), "rng": rng_state()}  # after it
    checkpoint(final_runtime)
    print(f"final eval return {summary['final_eval_return']:.1f} "
          f"(best {summary['best_eval_return']:.1f}) after {frames} frames; "
          f"run folder {run.path}")
    return summary


if __name__ == "__main__":
    hydra_main(Path(__file__).parent, "config", check_config, train)
