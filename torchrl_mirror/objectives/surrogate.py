r"""The policy-gradient surrogate (report eqs. 11, 43) and a critic loss, as LossModules.

L(θ) = Ê[π_θ(a|s)/q(a|s) · Â(s, a)], with q the behaviour policy whose log-probability
the collector stored (``action_log_prob``). At θ = θ_old its gradient is Lemma 2's
policy gradient. When the batch has no ``advantage``, TorchRL's GAE (or any value
estimator set with TorchRL's ``make_value_estimator``) computes it from the critic.

Example:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from tensordict.nn import TensorDictModule
    >>> from torchrl.modules import ProbabilisticActor
    >>> actor = ProbabilisticActor(
    ...     TensorDictModule(torch.nn.Linear(3, 2), ["observation"], ["logits"]),
    ...     in_keys=["logits"], distribution_class=torch.distributions.Categorical)
    >>> batch = TensorDict({"observation": torch.randn(8, 3), "action": torch.zeros(8).long(),
    ...     "action_log_prob": torch.full((8,), -0.7), "advantage": torch.ones(8, 1)}, [8])
    >>> out = SurrogateLoss(actor)(batch)
    >>> out["loss_surrogate"].shape
    torch.Size([])
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey
from torchrl.data import TensorSpec
from torchrl.objectives.utils import ValueEstimators, dispatch_value_estimator, distance_loss

from torchrl_mirror.objectives.common import (
    KeyedLossModule,
    PolicyLossModule,
    check_positive,
    check_reduction,
    reduce,
)
from torchrl_mirror.objectives.functional import (
    SurrogateExtras,
    importance_weighted_surrogate,
    is_discrete,
)

__all__ = ["SurrogateLoss", "CriticLoss"]

_SUPPORTED = (ValueEstimators.TD0, ValueEstimators.TD1, ValueEstimators.TDLambda,
              ValueEstimators.GAE)


@dataclass
class _ValueKeys:
    """Keys read from the batch.

    Attributes:
        advantage: Â; computed by the value estimator when absent. Default ``"advantage"``.
        advantage_per_action: Â(s, ·) for every action, shape [..., |A|] (discrete
            actions). When present, the surrogate is the all-actions (vine) estimator
            Σ_a π_θ(a|s) Â(s, a), which needs no importance weight.
        value_target: the critic's regression target. Default ``"value_target"``.
        value: the critic's output. Default ``"state_value"``.
        action: the action taken. Default ``"action"``.
        sample_log_prob: log q(a|s) stored by the collector. Default ``"action_log_prob"``.
        reward, done, terminated: read by the value estimator under ``"next"``.
    """

    advantage: NestedKey = "advantage"
    advantage_per_action: NestedKey = "advantage_per_action"
    value_target: NestedKey = "value_target"
    value: NestedKey = "state_value"
    action: NestedKey = "action"
    sample_log_prob: NestedKey = "action_log_prob"
    reward: NestedKey = "reward"
    done: NestedKey = "done"
    terminated: NestedKey = "terminated"


class _ValueEstimatorMixin:
    """make_value_estimator for losses that hold ``critic_network`` (GAE by default)."""

    default_value_estimator = ValueEstimators.GAE
    critic_network: TensorDictModule | None

    def make_value_estimator(self, value_type: ValueEstimators = None, **hyperparams):
        if self.critic_network is None:
            raise ValueError(
                f"{type(self).__name__}: a value estimator needs critic_network; pass one, "
                "or put 'advantage' and 'value_target' in the batch"
            )
        value_type, hp = self._prepare_value_estimator_kwargs(value_type, **hyperparams)
        if value_type is None:
            return self
        gamma, lmbda = hp.get("gamma"), hp.get("lmbda")
        if gamma is not None and not 0 < float(gamma) <= 1:
            raise ValueError(f"{type(self).__name__}.make_value_estimator: gamma must be in "
                             f"(0, 1], got {gamma!r}")
        if lmbda is not None and not 0 <= float(lmbda) <= 1:
            raise ValueError(f"{type(self).__name__}.make_value_estimator: lmbda must be in "
                             f"[0, 1], got {lmbda!r}")
        keys = self.tensor_keys
        dispatch_value_estimator(
            self,
            value_type,
            supported=_SUPPORTED,
            tensor_keys={
                "advantage": keys.advantage,
                "value_target": keys.value_target,
                "value": keys.value,
                "reward": keys.reward,
                "done": keys.done,
                "terminated": keys.terminated,
            },
            **hp,
        )
        return self

    def _estimator_in_keys(self) -> list[NestedKey]:
        """What the value estimator reads: the critic's inputs now and at ``next``, and
        the ``next`` reward, done and terminated flags."""
        keys = self.tensor_keys
        critic_in = list(self.critic_network.in_keys)
        return [*critic_in, *[("next", k) for k in critic_in], ("next", keys.reward),
                ("next", keys.done), ("next", keys.terminated)]

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        self._set_in_keys()
        if self._value_estimator is not None:
            keys = self.tensor_keys
            self._value_estimator.set_keys(
                advantage=keys.advantage,
                value_target=keys.value_target,
                value=keys.value,
                reward=keys.reward,
                done=keys.done,
                terminated=keys.terminated,
            )

    def with_advantage(self, tensordict: TensorDictBase) -> TensorDictBase:
        """``tensordict`` itself when it holds the advantage; otherwise a shallow copy
        with ``advantage`` and ``value_target`` from this loss's value estimator. Call it
        once per batch before evaluating the loss many times (line searches, epochs of
        minibatches), so the estimator sees whole trajectories, once. A batch with
        ``advantage_per_action`` (the all-actions estimator) is returned as it is."""
        if tensordict.get(self.tensor_keys.advantage_per_action, None) is not None:
            return tensordict
        return self._ensure_advantage(tensordict)

    def _ensure_advantage(
        self, tensordict: TensorDictBase, key: NestedKey | None = None
    ) -> TensorDictBase:
        """Run the value estimator when the batch lacks ``key`` (default: advantage)."""
        key = self.tensor_keys.advantage if key is None else key
        if tensordict.get(key, None) is None:
            if self.critic_network is None:
                raise KeyError(
                    f"{type(self).__name__}: the batch has no {key!r} "
                    "and no critic_network was given to estimate it"
                )
            tensordict = tensordict.copy()
            with torch.no_grad():
                self.value_estimator(tensordict)
        return tensordict


class SurrogateLoss(_ValueEstimatorMixin, PolicyLossModule):
    """−Ê[π_θ/q · Â]: the importance-weighted policy-gradient surrogate (eq. 43).

    Args:
        actor_network: a TorchRL ``ProbabilisticActor``.
        critic_network: a value network writing ``state_value``; needed only when the
            batch carries no ``advantage`` (then GAE with γ = 0.99, λ = 0.95 by default;
            change with ``make_value_estimator``).
        normalize_advantage: standardise Â over the batch before use (sampled-action
            estimator only; ``advantage_per_action`` is used as given).
        reduction: ``"mean"``, ``"sum"`` or ``"none"``.
        action_spec: checked against the actor's distribution (default: the actor's spec).

    Outputs: ``loss_surrogate`` (−surrogate), ``surrogate`` (detached), ``ratio_mean``,
    ``approx_kl`` (k3 estimate of KL(q‖π_θ)), ``advantage_mean`` (of Â before any
    normalisation).
    """

    OUTPUTS = ("loss_surrogate", "surrogate", "ratio_mean", "approx_kl", "advantage_mean")
    _AcceptedKeys = _ValueKeys
    default_keys = _ValueKeys
    tensor_keys: _ValueKeys

    def __init__(
        self,
        actor_network: TensorDictModule,
        critic_network: TensorDictModule | None = None,
        *,
        normalize_advantage: bool = False,
        reduction: str = "mean",
        action_spec: TensorSpec | None = None,
    ) -> None:
        super().__init__()
        self.reduction = check_reduction(reduction)
        self.normalize_advantage = bool(normalize_advantage)
        self._init_actor(actor_network, action_spec)
        # A registered submodule, so .to(), state_dict() and functional calls see it. The
        # surrogate reads V under no_grad only: its gradient never reaches the critic.
        self.critic_network = critic_network

    def _default_in_keys(self) -> list[NestedKey]:
        keys = self.tensor_keys
        read = [*self.actor_network.in_keys, keys.action, keys.sample_log_prob]
        if self.critic_network is None:
            return [*read, keys.advantage]  # nothing can estimate it: the batch must hold it
        return [*read, *self._estimator_in_keys()]

    def per_example(self, tensordict: TensorDictBase):
        """(π_θ/q · Â per example with gradient, extras, Â) — for line searches."""
        keys = self.tensor_keys
        per_action = tensordict.get(keys.advantage_per_action, None)
        if per_action is not None:
            return self._all_actions(tensordict, per_action)
        tensordict = self._ensure_advantage(tensordict)
        advantage = tensordict.get(keys.advantage)
        action = self._require(tensordict, keys.action, "the action taken").detach()
        old_log_prob = self._require(
            tensordict, keys.sample_log_prob, "log-probability stored by the collector"
        ).detach()  # data: a batch gathered with gradients on keeps no graph through it
        log_prob = self.per_state(self.current_dist(tensordict).log_prob(action), tensordict)
        old_log_prob = self.per_state(old_log_prob, tensordict)
        if advantage.shape != log_prob.shape:
            if advantage.numel() != log_prob.numel():
                raise ValueError(
                    f"{type(self).__name__}: {keys.advantage!r} has shape "
                    f"{tuple(advantage.shape)}, expected one value per example: "
                    f"{tuple(log_prob.shape)} or {(*log_prob.shape, 1)}"
                )
            advantage = advantage.reshape(log_prob.shape)
        raw = advantage
        if self.normalize_advantage and advantage.numel() > 1:
            advantage = (advantage - advantage.mean()) / advantage.std().clamp_min(1e-8)
        value, extras = importance_weighted_surrogate(log_prob, old_log_prob, advantage)
        return value, extras, raw

    def _all_actions(self, tensordict: TensorDictBase, per_action: torch.Tensor):
        dist = self.current_dist(tensordict)
        if not is_discrete(dist):
            raise ValueError(
                f"SurrogateLoss: {self.tensor_keys.advantage_per_action!r} needs a discrete "
                f"actor, got {type(dist).__name__}"
            )
        probs = dist.probs
        if per_action.shape != probs.shape:
            raise ValueError(
                f"SurrogateLoss: {self.tensor_keys.advantage_per_action!r} has shape "
                f"{tuple(per_action.shape)}, the policy's probabilities {tuple(probs.shape)}"
            )
        per_action = per_action.detach().to(probs.dtype)
        behaviour = self.behaviour_dist(tensordict).probs
        value = (probs * per_action).sum(-1)
        with torch.no_grad():
            ratio = torch.ones_like(value)  # no importance weights in this estimator
            log_r = torch.log(probs.clamp_min(1e-30)) - torch.log(behaviour.clamp_min(1e-30))
            approx_kl = (behaviour * -log_r).sum(-1)  # KL(q‖π_θ)
        return value, SurrogateExtras(ratio, approx_kl), (behaviour * per_action).sum(-1)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        value, extras, advantage = self.per_example(tensordict)
        values = {
            "loss_surrogate": reduce(-value, self.reduction),
            "surrogate": value.detach().mean(),
            "ratio_mean": extras.ratio.mean(),
            "approx_kl": extras.approx_kl.mean(),
            "advantage_mean": advantage.detach().mean(),
        }
        return self._outputs(values)


class CriticLoss(_ValueEstimatorMixin, KeyedLossModule):
    """coeff · distance(V(s), target): the critic's regression loss.

    The target is ``value_target`` from the batch, or computed by the value estimator
    (GAE by default) when absent.

    Args:
        critic_network: a TorchRL value network writing ``state_value``.
        coeff: weight of the loss (> 0).
        loss_function: ``"l2"``, ``"l1"`` or ``"smooth_l1"``.
        reduction: ``"mean"``, ``"sum"`` or ``"none"``.

    Outputs: ``loss_critic``, ``explained_variance`` (detached).
    """

    OUTPUTS = ("loss_critic", "explained_variance")
    _AcceptedKeys = _ValueKeys
    default_keys = _ValueKeys
    tensor_keys: _ValueKeys

    def __init__(
        self,
        critic_network: TensorDictModule,
        *,
        coeff: float = 1.0,
        loss_function: str = "l2",
        reduction: str = "mean",
    ) -> None:
        super().__init__()
        if loss_function not in ("l2", "l1", "smooth_l1"):
            raise ValueError(f"loss_function must be l2, l1 or smooth_l1, got {loss_function!r}")
        check_positive("coeff", coeff)
        self.reduction = check_reduction(reduction)
        self.loss_function = loss_function
        self.critic_network = critic_network
        self.register_coeff_buffer("coeff", float(coeff))

    def _default_in_keys(self) -> list[NestedKey]:
        return self._estimator_in_keys()

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        tensordict = self._ensure_advantage(tensordict, self.tensor_keys.value_target)
        target = tensordict.get(self.tensor_keys.value_target).detach()
        prediction = self.critic_network(
            tensordict.select(*self.critic_network.in_keys, strict=False).copy()
        ).get(self.tensor_keys.value, None)
        if prediction is None:
            raise KeyError(
                f"CriticLoss: the critic wrote no {self.tensor_keys.value!r} (it writes "
                f"{self.critic_network.out_keys}); set the key with .set_keys(value=...)"
            )
        if target.shape != prediction.shape:
            raise ValueError(
                f"CriticLoss: {self.tensor_keys.value_target!r} has shape "
                f"{tuple(target.shape)} and the critic's {self.tensor_keys.value!r} "
                f"{tuple(prediction.shape)}: give one target per value, of the same shape"
            )
        loss = self.coeff * distance_loss(prediction, target, self.loss_function)
        with torch.no_grad():
            explained = 1 - (target - prediction).var() / target.var().clamp_min(1e-12)
        values = {"loss_critic": reduce(loss, self.reduction), "explained_variance": explained}
        return self._outputs(values)
