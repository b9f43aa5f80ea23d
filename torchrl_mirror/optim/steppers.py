r"""MirrorDescent and DualAveraging as ``torchrl.trainers.OptimizationStepper`` s.

With these, TRPO (or MDPO, REPS, A3C) runs inside a user's own
``torchrl.trainers.Trainer``: the Trainer collects, the stepper takes the policy step and
optionally fits a critic, and both are saved in the Trainer's checkpoints.

Example:
    >>> import torch
    >>> from tensordict.nn import TensorDictModule
    >>> from torchrl.collectors import Collector
    >>> from torchrl.modules import ProbabilisticActor, ValueOperator
    >>> from torchrl.trainers import Trainer
    >>> from torchrl_mirror.envs import FiniteMDPEnv
    >>> from torchrl_mirror.exact import FiniteMDP
    >>> from torchrl_mirror.objectives import (ConditionalDivergenceLoss, CriticLoss,
    ...                                        SurrogateLoss)
    >>> from torchrl_mirror.optim import MirrorDescent
    >>> env = FiniteMDPEnv(FiniteMDP.garnet(6, 3, 2, seed=0), batch_size=[8], seed=0)
    >>> actor = ProbabilisticActor(
    ...     TensorDictModule(torch.nn.Linear(6, 3), ["observation"], ["logits"]),
    ...     in_keys=["logits"], distribution_class=torch.distributions.Categorical,
    ...     return_log_prob=True)
    >>> critic = ValueOperator(torch.nn.Linear(6, 1), in_keys=["observation"])
    >>> surrogate = SurrogateLoss(actor, critic)
    >>> _ = surrogate.make_value_estimator(gamma=0.9, lmbda=0.95)
    >>> stepper = MirrorDescentStepper(
    ...     MirrorDescent(surrogate, ConditionalDivergenceLoss(actor), max_kl=0.01),
    ...     critic_loss=CriticLoss(critic), critic_optimizer=torch.optim.Adam(critic.parameters()))
    >>> collector = Collector(env, actor, frames_per_batch=64, total_frames=128,
    ...                       auto_register_policy_transforms=False)
    >>> trainer = Trainer(collector=collector, total_frames=128, frame_skip=1,
    ...                   optim_steps_per_batch=1, loss_module=surrogate,
    ...                   optimization_stepper=stepper, progress_bar=False)
    >>> trainer.train()
    >>> stepper.mirror_descent.iteration
    2
"""

from __future__ import annotations

import copy
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.trainers import OptimizationStepper

from torchrl_mirror.objectives import CriticLoss
from torchrl_mirror.objectives.common import check_positive_int
from torchrl_mirror.optim.dual_averaging import DualAveraging
from torchrl_mirror.optim.kl_schedule import MaxKLSchedule
from torchrl_mirror.optim.mirror_descent import MirrorDescent
from torchrl_mirror.optim.state import load_optimizer_state

__all__ = ["MirrorDescentStepper", "DualAveragingStepper"]


class _PolicyStepper(OptimizationStepper):
    """One policy update and an optional critic fit per Trainer step.

    The surrogate's value estimator (the user's, from ``make_value_estimator``) runs once
    per batch, in the batch itself: the policy update, every line-search trial and the
    critic fit then read the same ``advantage`` and ``value_target``. A batch that already
    holds ``advantage`` is used as given. ``state_dict`` holds the policy's and the
    critic's weights and both optimizers' states, so a Trainer checkpoint restores all.
    """

    def __init__(
        self,
        policy_optimizer: MirrorDescent | DualAveraging,
        critic_loss: CriticLoss | None = None,
        critic_optimizer: torch.optim.Optimizer | None = None,
        critic_steps: int = 1,
    ) -> None:
        if (critic_loss is None) != (critic_optimizer is None):
            raise ValueError("give critic_loss and critic_optimizer together, or neither")
        self.policy_optimizer = policy_optimizer
        self.critic_loss, self.critic_optimizer = critic_loss, critic_optimizer
        self.critic_steps = check_positive_int("critic_steps", critic_steps)

    @property
    def surrogate(self):
        return self.policy_optimizer.surrogate

    def estimate_advantage(self, batch: TensorDictBase) -> TensorDictBase:
        """Write ``advantage`` and ``value_target`` into ``batch`` (in place) with the
        surrogate's value estimator, unless the batch already holds an advantage."""
        surrogate = self.surrogate
        keys = surrogate.tensor_keys
        if batch.get(keys.advantage, None) is None and surrogate.critic_network is not None:
            with torch.no_grad():
                surrogate.value_estimator(batch)
        return batch

    def step(self, trainer: Any, sub_batch: TensorDictBase) -> TensorDictBase:
        batch = self.estimate_advantage(sub_batch)
        info = self.policy_optimizer.step(batch)
        if self.critic_loss is not None:
            for _ in range(self.critic_steps):
                out = self.critic_loss(batch)
                self.critic_optimizer.zero_grad()
                out["loss_critic"].backward()
                self.critic_optimizer.step()
            info["loss_critic"] = out["loss_critic"].detach()
            info["explained_variance"] = out["explained_variance"]
        return info.apply(lambda t: t.float())

    def _modules(self) -> dict[str, torch.nn.Module]:
        """The networks whose weights are state (the losses' coefficients and the value
        estimator's γ, λ are settings and stay as constructed)."""
        modules = {"actor": self.surrogate.actor_network}
        critic = (self.critic_loss.critic_network if self.critic_loss is not None
                  else self.surrogate.critic_network)
        if critic is not None:
            modules["critic"] = critic
        return modules

    def state_dict(self) -> dict[str, Any]:
        return {
            "policy": self.policy_optimizer.state_dict(),
            **{name: copy.deepcopy(module.state_dict())
               for name, module in self._modules().items()},
            "critic_optimizer": copy.deepcopy(self.critic_optimizer.state_dict())
            if self.critic_optimizer is not None
            else None,
        }

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        for name, module in self._modules().items():
            if name in state_dict:
                module.load_state_dict(state_dict[name])
        self.policy_optimizer.load_state_dict(state_dict["policy"])
        if self.critic_optimizer is not None and state_dict["critic_optimizer"] is not None:
            load_optimizer_state(self.critic_optimizer, state_dict["critic_optimizer"])


class MirrorDescentStepper(_PolicyStepper):
    """A :class:`MirrorDescent` step (and an optional critic fit) per Trainer step.

    Args:
        mirror_descent: the policy optimizer.
        critic_loss: a :class:`~torchrl_mirror.objectives.CriticLoss`, fitted after the
            policy step (the advantages of the step were computed before it).
        critic_optimizer: the critic's torch optimizer.
        critic_steps: critic gradient steps per Trainer step.
        max_kl_schedule: a :class:`~torchrl_mirror.optim.MaxKLSchedule` for a trust-region
            ``mirror_descent``: before each step its bound is set to
            ``max_kl_schedule(trainer.collected_frames / trainer.total_frames)`` (the
            Trainer counts the frames of the batch being stepped on), so the Trainer's
            own frame count drives it and a restored Trainer continues it.
    """

    def __init__(self, mirror_descent: MirrorDescent, critic_loss: CriticLoss | None = None,
                 critic_optimizer: torch.optim.Optimizer | None = None,
                 critic_steps: int = 1, max_kl_schedule: MaxKLSchedule | None = None) -> None:
        super().__init__(mirror_descent, critic_loss, critic_optimizer, critic_steps)
        if max_kl_schedule is not None and not hasattr(mirror_descent.config, "max_kl"):
            raise ValueError("max_kl_schedule needs a trust-region step (mode='trust_region'), "
                             f"got {type(mirror_descent).__name__}")
        self.max_kl_schedule = max_kl_schedule

    def step(self, trainer: Any, sub_batch: TensorDictBase) -> TensorDictBase:
        if self.max_kl_schedule is not None:
            self.policy_optimizer.config.max_kl = self.max_kl_schedule(
                trainer.collected_frames / trainer.total_frames)
        return super().step(trainer, sub_batch)

    @property
    def mirror_descent(self) -> MirrorDescent:
        return self.policy_optimizer


class DualAveragingStepper(_PolicyStepper):
    """A :class:`DualAveraging` step (and an optional critic fit) per Trainer step.

    Args:
        dual_averaging: the policy optimizer.
        critic_loss: a :class:`~torchrl_mirror.objectives.CriticLoss`, fitted after the
            policy step.
        critic_optimizer: the critic's torch optimizer.
        critic_steps: critic gradient steps per Trainer step.
    """

    def __init__(self, dual_averaging: DualAveraging, critic_loss: CriticLoss | None = None,
                 critic_optimizer: torch.optim.Optimizer | None = None,
                 critic_steps: int = 1) -> None:
        super().__init__(dual_averaging, critic_loss, critic_optimizer, critic_steps)

    @property
    def dual_averaging(self) -> DualAveraging:
        return self.policy_optimizer
