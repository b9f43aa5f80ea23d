"""TorchRL's own PPO (``ClipPPOLoss``) on this project's collection path, under the protocol.

    python benchmarks/peers/torchrl_ppo.py --env CartPole-v1 --seed 0 --frames 100000 --out run.json
    python benchmarks/peers/torchrl_ppo.py --env Acrobot-v1 --override optim.lr=0.002 --out run.json

The ecosystem's PPO with everything but the policy update taken from ``recipes/mdpo``:
the same config (``recipes/mdpo/config.yaml`` with the env's group option), envs,
networks, TorchRL ``Collector``, GAE, critic fit and evaluation (the training envs with
the config's ``env.stagger_starts`` and ``env.reward_scale``, as the recipe's). Each iteration takes
the same ``optim.epochs`` passes of ``optim.minibatch`` Adam steps at ``optim.lr`` (on the
same ``optim.lr_schedule``), on
PPO's clipped objective (ε = 0.2, no entropy bonus) instead of MDPO's penalized one. A
comparison with MDPO therefore isolates the update rule. Runs in this project's own
interpreter (it needs torchrl_mirror, not the ``bench`` extra).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import torch
from common import package_versions, parse_args, write_result
from omegaconf import OmegaConf
from torchrl.collectors import Collector
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
from torchrl_mirror.envs import make_env  # noqa: E402
from torchrl_mirror.models import make_actor, make_critic  # noqa: E402
from torchrl_mirror.objectives import CriticLoss  # noqa: E402
from torchrl_mirror.optim import progress_lr_decay  # noqa: E402
from torchrl_mirror.training import (  # noqa: E402
    compose_config,
    env_options,
    evaluation_seed,
    fit_critic,
    make_evaluator,
    training_env_options,
)

GROUPS = {"CartPole-v1": "cartpole", "Acrobot-v1": "acrobot", "Pendulum-v1": "pendulum"}
CLIP_EPSILON = 0.2


def main() -> None:
    args = parse_args(__doc__.splitlines()[0], lambda parser: parser.add_argument(
        "--override", action="append", default=[], metavar="KEY=VALUE",
        help="a Hydra override of recipes/mdpo's config (repeatable), e.g. optim.lr=0.002"))
    cfg, _ = compose_config(ROOT / "recipes" / "mdpo", "config",
                            [f"env={GROUPS[args.env]}", *args.override])
    torch.manual_seed(args.seed)
    torch.set_num_threads(1)
    # the training envs as the recipe builds them (staggered starts, reward scale: the
    # config's), the evaluation envs whole and unscaled
    env = make_env(args.env, cfg.env.num_envs, seed=args.seed, **training_env_options(cfg))
    obs_dim = env.observation_spec["observation"].shape[-1]
    actor = make_actor(obs_dim, env.action_spec_unbatched, cfg.model.hidden,
                       cfg.model.activation)
    critic = make_critic(obs_dim, cfg.model.critic_hidden, cfg.model.activation)
    gae = GAE(gamma=cfg.loss.gamma, lmbda=cfg.loss.gae_lambda, value_network=critic)
    ppo = ClipPPOLoss(actor, None, clip_epsilon=CLIP_EPSILON, entropy_bonus=False,
                      normalize_advantage=cfg.loss.normalize_advantage)
    policy_optim = torch.optim.Adam(actor.parameters(), lr=cfg.optim.lr)
    critic_loss = CriticLoss(critic)
    critic_optim = torch.optim.Adam(critic.parameters(), lr=cfg.optim.critic_lr)
    collector = Collector(env, actor, frames_per_batch=cfg.collector.frames_per_batch,
                          total_frames=args.frames, auto_register_policy_transforms=False,
                          track_traj_ids=False)
    evaluate = make_evaluator(actor, args.env, args.episodes, cfg.eval.max_steps,
                              seed=evaluation_seed(args.seed, args.episodes), **env_options(cfg))
    generator = torch.Generator().manual_seed(args.seed)

    curve, eval_seconds, next_eval, frames, behaviour = [], 0.0, 0, 0, []
    # both rates on the config's optim.lr_schedule over the run's frames, as the recipe's
    lr_decays = [progress_lr_decay(optimizer, lambda: frames / args.frames,
                                   cfg.optim.lr_schedule)
                 for optimizer in (policy_optim, critic_optim)]
    start = time.perf_counter()

    def maybe_evaluate(force: bool = False) -> None:
        nonlocal eval_seconds, next_eval
        if frames < next_eval and not force:
            return
        began = time.perf_counter()
        curve.append((frames, float(evaluate())))
        eval_seconds += time.perf_counter() - began
        while next_eval <= frames:
            next_eval += args.interval

    maybe_evaluate()
    for batch in collector:
        frames += batch.numel()
        with torch.no_grad():
            gae(batch)
        flat = batch.reshape(-1)
        for _ in range(cfg.optim.epochs):
            order = torch.randperm(flat.numel(), generator=generator)
            last_epoch = []  # ClipPPOLoss's kl_approx and clip_fraction, detached
            for first in range(0, flat.numel(), cfg.optim.minibatch):
                out = ppo(flat[order[first:first + cfg.optim.minibatch]])
                policy_optim.zero_grad()
                out["loss_objective"].backward()
                policy_optim.step()
                last_epoch.append(torch.stack([out["kl_approx"], out["clip_fraction"]]))
        kl, clipped = torch.stack(last_epoch).mean(0).tolist()
        with torch.no_grad():  # the updated policy on the batch's states, as MDPO logs it
            entropy = actor.get_dist(flat.select(*actor.in_keys)).entropy().mean().item()
        behaviour.append({"frames": frames, "kl_approx": kl, "clip_fraction": clipped,
                          "policy_entropy": entropy,
                          "lr": policy_optim.param_groups[0]["lr"]})  # this update's
        fit_critic(critic_loss, critic_optim, flat, cfg.optim.critic_epochs,
                   cfg.optim.critic_minibatch)
        for decay in lr_decays:
            decay.step()
        maybe_evaluate()
    collector.shutdown()
    wall = time.perf_counter() - start - eval_seconds
    if curve[-1][0] != frames:
        maybe_evaluate(force=True)
    settings = {"recipe_config": "recipes/mdpo/config.yaml", "env_group": GROUPS[args.env],
                "overrides": args.override,
                "clip_epsilon": CLIP_EPSILON, **OmegaConf.to_container(cfg.optim)}
    write_result(args.out, library="torchrl", algorithm="PPO (ClipPPOLoss)", env=args.env,
                 seed=args.seed, frames=frames, wall_s=wall, curve=curve, settings=settings,
                 versions=package_versions("torchrl", "tensordict", "torch", "gymnasium"),
                 behaviour=behaviour)  # per iteration: last epoch's mean KL and clipping; entropy


if __name__ == "__main__":
    main()
