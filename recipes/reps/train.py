"""REPS: mirror descent with the Shannon divergence D_S, from samples (report §2.3, eq. 32).

Each iteration collects ``collector.frames_per_batch`` frames with the current policy;
their state-action distribution is q. It then solves the REPS dual

    min_{V, η_P > 0}  η_P ε + η_P log (1/N) Σ_i exp(δ̂_i / η_P),
    δ̂_i = r_i + γ V(s'_i) − V(s_i)     (γ = 1: the average-reward form),

by L-BFGS (``loss.form=returns``: δ̂_i = G_i − V(s_i), the episodic variant). The
weights w_i ∝ exp(δ̂_i / η_P) are the next state-action distribution μ, with
D_S(μ‖q) ≤ ε. The policy is then fitted to them by weighted maximum likelihood. There is
no critic training loop and no learning rate on the dual: V and η_P come from the dual.

    python recipes/reps/train.py                                   # CartPole-v1
    python recipes/reps/train.py --config-name config_pendulum     # Gaussian policy
    python recipes/reps/train.py --config-name config_riverswim    # finite MDP, exact ρ
    python recipes/reps/train.py --config-name config_atari        # Breakout, 64×64 frames
    python recipes/reps/train.py env.id=finite/Garnet-20-4-3-s0 --config-name config_riverswim

Writes config.yaml, summary.json, learning_curve.png, the logger's files and
checkpoints/ to the run folder (hydra.run.dir=DIR to choose it).
"""

from __future__ import annotations

from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf
from torchrl.collectors import Collector
from torchrl.objectives.value import GAE
from torchrl.objectives.value.functional import reward2go

from torchrl_mirror.envs import is_atari, is_finite, make_env
from torchrl_mirror.models import ACTIVATIONS, make_critic
from torchrl_mirror.objectives import (
    CriticLoss,
    IdentityFeatures,
    PolynomialFeatures,
    RandomFourierFeatures,
    REPSDualLoss,
    SurrogateLoss,
    linear_value_network,
)
from torchrl_mirror.optim import MirrorDescent, load_optimizer_state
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
    hydra_main,
    load_checkpoint,
    load_runtime_state,
    logger_options,
    make_evaluator,
    parameter_checksum,
    resolve_device,
    rng_state,
    runtime_state,
    save_checkpoint,
    saved_runtime,
    training_env_options,
)

VALUE_KINDS = ("polynomial", "fourier", "mlp", "tabular")


def check_config(cfg: DictConfig) -> None:
    """Every setting that can be checked before any work, with a message naming it."""
    check_common(cfg)
    check(not is_atari(cfg.env.id) or cfg.loss.form == "advantage", "loss.form",
          "ALE frames need loss.form=advantage (a V of 4096 inputs fitted by the dual "
          "fits each batch exactly); see config_atari")
    check(cfg.model.activation in ACTIVATIONS, "model.activation",
          f"one of {sorted(ACTIVATIONS)}, got {cfg.model.activation!r}")
    check(cfg.value.kind in VALUE_KINDS, "value.kind",
          f"one of {VALUE_KINDS}, got {cfg.value.kind!r}")
    check(cfg.value.kind != "tabular" or is_finite(cfg.env.id), "value.kind",
          "tabular needs a finite/... env (one-hot observations)")
    check(cfg.value.fourier_features >= 1, "value.fourier_features",
          f"must be ≥ 1, got {cfg.value.fourier_features}")
    check(cfg.value.length_scale > 0, "value.length_scale",
          f"must be > 0, got {cfg.value.length_scale}")
    check(cfg.loss.epsilon > 0, "loss.epsilon", f"must be > 0, got {cfg.loss.epsilon}")
    check(cfg.loss.form in ("bellman", "returns", "advantage"), "loss.form",
          f"bellman, returns or advantage, got {cfg.loss.form!r}")
    check(cfg.loss.form != "advantage" or cfg.value.kind != "tabular", "value.kind",
          "loss.form=advantage fits V as a critic by regression; use mlp, fourier or "
          "polynomial")
    check(0 <= cfg.loss.gae_lambda <= 1, "loss.gae_lambda",
          f"must be in [0, 1], got {cfg.loss.gae_lambda}")
    for key in ("critic_lr", "critic_epochs", "critic_minibatch"):
        check(cfg.value[key] > 0, f"value.{key}", f"must be > 0, got {cfg.value[key]}")
    check(cfg.loss.next_value in ("sample", "state_action_mean"), "loss.next_value",
          f"sample or state_action_mean, got {cfg.loss.next_value!r}")
    check(cfg.loss.form == "bellman" or cfg.loss.next_value == "sample", "loss.next_value",
          "state_action_mean averages r + γV(s'); it needs loss.form=bellman")
    check(0 < cfg.loss.discount <= 1, "loss.discount",
          f"must be in (0, 1], got {cfg.loss.discount}")
    for key in ("dual_iterations", "dual_rounds", "fit_steps", "fit_lr"):
        check(cfg.optim[key] > 0, f"optim.{key}", f"must be > 0, got {cfg.optim[key]}")
    check(0 <= cfg.optim.min_ess <= 1, "optim.min_ess", f"must be in [0, 1], got "
          f"{cfg.optim.min_ess}")


def make_value_network(cfg: DictConfig, obs_dim: int):
    """V for the dual: linear in [o, o², 1], in random Fourier features, tabular, or an MLP.

    The recipe keeps V in float64: with float32 V the L-BFGS solve of the dual stalls
    short of flow balance on large batches (tests/optim/test_reps_step.py)."""
    kind = cfg.value.kind
    if kind == "mlp":
        return make_critic(obs_dim, cfg.value.hidden, cfg.model.activation)
    features = {
        "polynomial": lambda: PolynomialFeatures(obs_dim),
        "fourier": lambda: RandomFourierFeatures(obs_dim, cfg.value.fourier_features,
                                                 cfg.value.length_scale, seed=cfg.seed),
        "tabular": lambda: IdentityFeatures(obs_dim),
    }[kind]()
    return linear_value_network(features)


def train(cfg: DictConfig, run: RunFolder) -> dict:
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    device = resolve_device(cfg.device)

    # 1. environments (finite MDPs are evaluated exactly, gym envs on seeded copies)
    env = make_env(cfg.env.id, cfg.env.num_envs, seed=cfg.seed, device=device,
                   **training_env_options(cfg))
    obs_dim = env.observation_spec["observation"].shape[-1]
    mdp = env.base_env.mdp if is_finite(cfg.env.id) else None

    # 2. the policy, and V of the dual
    actor = configured_actor(cfg, obs_dim, env.action_spec_unbatched).to(device)
    advantage_form = cfg.loss.form == "advantage"
    if advantage_form:  # V is GAE's critic, fitted by regression; the dual is in η_P only
        value = make_value_network(cfg, obs_dim).to(device)
        gae = GAE(gamma=cfg.loss.discount, lmbda=cfg.loss.gae_lambda, value_network=value)
        critic_loss = CriticLoss(value)
        critic_optim = torch.optim.Adam(value.parameters(), lr=cfg.value.critic_lr, fused=True)
    else:
        value = make_value_network(cfg, obs_dim).to(device, torch.float64)  # a precise dual

    # 3. the D_S step: the REPS dual, minimised by L-BFGS, then a weighted ML fit
    dual = REPSDualLoss(None if advantage_form else value, epsilon=cfg.loss.epsilon,
                        discount=cfg.loss.discount, form=cfg.loss.form,
                        next_value=cfg.loss.next_value)
    reps = MirrorDescent(
        SurrogateLoss(actor), mode="closed_form", dual=dual,
        dual_iterations=cfg.optim.dual_iterations, dual_rounds=cfg.optim.dual_rounds,
        fit_steps=cfg.optim.fit_steps, fit_lr=cfg.optim.fit_lr,
        min_ess=cfg.optim.min_ess,
    )

    # 4. resume: parameters, optimizer state, counters and evaluation curve now; the
    #    collection's, the evaluation's and the RNG state once they are built (step 6)
    frames, iteration, curve, resumed_from, diagnostics, state = 0, 0, EvalCurve(), None, [], None
    if cfg.checkpoint.resume is not None:
        state = load_checkpoint(cfg.checkpoint.resume)
        check_same_env(state, cfg)
        changed_settings(state, cfg)  # one line each; this run's settings are the ones used
        actor.load_state_dict(state["actor"])
        dual.load_state_dict(state["dual"])  # V's weights and η_P; ε is a setting:
        dual.epsilon.fill_(cfg.loss.epsilon)  # this run's, not the checkpoint's buffer
        if advantage_form:
            value.load_state_dict(state["critic"])
            load_optimizer_state(critic_optim, state["critic_optimizer"])
        reps.load_state_dict(state["mirror_descent"])
        frames, iteration = state["frames"], state["iteration"]
        curve = EvalCurve([tuple(point) for point in state["eval_curve"]])
        diagnostics = state["diagnostics"]
        resumed_from = {"frames": frames, "iteration": iteration,
                        "actor_checksum": parameter_checksum(actor),
                        "code_version": state.get("code_version")}  # the code before
        if advantage_form:
            resumed_from["critic_checksum"] = parameter_checksum(value)
        check(frames < cfg.collector.total_frames, "collector.total_frames",
              f"the checkpoint is already at {frames} frames")

    def checkpoint(runtime: dict) -> None:
        save_checkpoint(run.checkpoints / f"iteration_{iteration:06d}.pt", {
            "frames": frames, "iteration": iteration, "eval_curve": curve.points,
            "diagnostics": diagnostics, "actor": actor.state_dict(),
            "dual": dual.state_dict(), "mirror_descent": reps.state_dict(),
            "runtime": runtime,  # envs, pending observations, RNG: an exact resume
            "config": OmegaConf.to_container(cfg),
            "code_version": tracker.code_version,  # the commit this run started on
            **({"critic": value.state_dict(), "critic_optimizer": critic_optim.state_dict()}
               if advantage_form else {}),
        })

    # 5. evaluation: exact ρ(π) on a finite MDP, else the deterministic policy on
    #    separate envs seeded 10000 + episodes · seed
    evaluate = make_evaluator(actor, cfg.env.id, cfg.eval.episodes, cfg.eval.max_steps,
                              seed=evaluation_seed(cfg.seed, cfg.eval.episodes), device=device,
                              policy=cfg.eval.policy, **env_options(cfg))

    tracker = Tracker(run, algorithm="reps", env_id=cfg.env.id,
                      total_frames=cfg.collector.total_frames, evaluate=evaluate,
                      eval_interval=cfg.eval.interval_frames,
                      **logger_options(cfg), frames=frames, curve=curve)
    collector = Collector(
        env, actor, frames_per_batch=cfg.collector.frames_per_batch,
        total_frames=cfg.collector.total_frames - frames, device=device,
        auto_register_policy_transforms=False, track_traj_ids=False,
    )
    if state is not None:  # the envs, their pending observations and the RNG: exact
        load_runtime_state(saved_runtime(state),
                           collector=collector, evaluator=evaluate)
    tracker.start()

    # 6. the loop: collect → (returns) → dual by L-BFGS → weighted ML fit → evaluate
    for batch in collector:
        iteration += 1
        if cfg.loss.form == "returns":  # G_t within each trajectory, cut at the batch end
            batch["return_to_go"] = reward2go(batch["next", "reward"], batch["next", "done"],
                                              gamma=cfg.loss.discount, time_dim=-2)
        if advantage_form:  # Â by GAE with the critic, then the critic's regression fit
            with torch.no_grad():
                gae(batch)
        info = reps.step(batch.reshape(-1))
        if advantage_form:
            fit_critic(critic_loss, critic_optim, batch, cfg.value.critic_epochs,
                       cfg.value.critic_minibatch)
        row = {key: float(info[key]) for key in ("temperature", "dual", "kl", "ess")}
        row.update(frames=tracker.frames + batch.numel(), epsilon=float(dual.epsilon),
                   restored=bool(info["restored"]))
        diagnostics.append(row)
        tracker.log({k: v for k, v in row.items() if k != "frames"})
        done = batch["next", "done"].squeeze(-1)
        postfix = {"kl": row["kl"], "ess": row["ess"]}
        if done.any():
            postfix["train_return"] = batch["next", "episode_reward"][done].mean().item()
        tracker.update(batch.numel(), **postfix)
        frames = tracker.frames
        if cfg.checkpoint.interval and iteration % cfg.checkpoint.interval == 0:
            checkpoint(runtime_state(collector=collector, evaluator=evaluate))
    final_runtime = runtime_state(collector=collector)  # before shutdown closes the envs
    collector.shutdown()

    # 7. summary.json (with the dual's diagnostics) and the learning curve
    extra = {"resumed_from": resumed_from, "diagnostics": diagnostics}
    if mdp is not None:
        rho_star = mdp.solve().rho.item()
        extra.update(optimal_average_reward=rho_star,
                     relative_gap=(rho_star - tracker.curve.final) / abs(rho_star))
    summary = tracker.finish(
        title=f"REPS (ε = {cfg.loss.epsilon}) on {cfg.env.id}", **extra)
    final_runtime |= {"evaluator": evaluate.state_dict(), "rng": rng_state()}  # after it
    checkpoint(final_runtime)
    print(f"final eval return {summary['final_eval_return']:.4g} "
          f"(best {summary['best_eval_return']:.4g}) after {frames} frames; "
          f"run folder {run.path}")
    return summary


if __name__ == "__main__":
    hydra_main(Path(__file__).parent, "config", check_config, train)
