r"""The Shannon divergence D_S in its sample form: the REPS dual as a LossModule.

Mirror descent with D_S on state-action distributions (report eq. 32) is REPS. From a batch
(s_i, a_i, r_i, s'_i) ∼ q its constrained form max ρ s.t. D_S(μ‖q) ≤ ε has the dual
(Peters, Mülling & Altün 2010; temperature η_P = 1/η):

    ĝ(V, η_P) = η_P ε + η_P log (1/N) Σ_i exp(δ̂_i / η_P),
    δ̂_i = r_i + γ V(s'_i) − V(s_i)      (γ = 1: average reward, the unified view).

With stochastic transitions δ̂ uses one sampled next state inside the exponential, so
by Jensen's inequality the large-batch limit of ĝ is not the exact dual (which has
Σ_y P(y|x,a) V(y) inside): sample REPS converges to a slightly different step than
``torchrl_mirror.exact.mirror_descent_step(..., "shannon")``, the more so the larger the
step 1/η_P. With deterministic transitions the two coincide.

The episodic variant (``form="returns"``) replaces the Bellman error by the return:
δ̂_i = G_i − V(s_i), with G_i the (discounted) reward-to-go of sample i read from the
batch (key ``return_to_go``), and V a baseline.

``form="advantage"`` takes δ̂_i = Â_i from the batch (key ``advantage``, e.g. GAE with a
critic fitted by regression) and minimises ĝ over η_P alone. The V of the dual's Bellman
form then becomes the critic of Â: the state-marginal constraint is traded for the
critic's lower-variance, bootstrapped estimate of the action's effect. This is the E-step
of V-MPO (Song et al. 2019) and of AWR with a KL-set temperature; ``value_network`` is
``None``.

Minimising ĝ over V (a TorchRL value network, e.g. linear in features) and η_P > 0 gives
the weights w_i ∝ exp(δ̂_i/η_P) of the next state-action distribution; the policy is then
fitted by weighted maximum likelihood max Σ w_i log π(a_i|s_i) (:meth:`weights`).

Example:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from tensordict.nn import TensorDictModule
    >>> value = TensorDictModule(torch.nn.Linear(3, 1), ["observation"], ["state_value"])
    >>> loss = REPSDualLoss(value, epsilon=0.5)
    >>> batch = TensorDict({"observation": torch.randn(16, 3),
    ...     "next": {"observation": torch.randn(16, 3), "reward": torch.randn(16, 1),
    ...              "terminated": torch.zeros(16, 1, dtype=torch.bool)}}, [16])
    >>> out = loss(batch)
    >>> bool(torch.isfinite(out["loss_reps_dual"])) and float(out["temperature"]) == 1.0
    True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey

from torchrl_mirror.objectives.common import KeyedLossModule, check_positive
from torchrl_mirror.objectives.functional import RepsDualExtras, reps_dual

__all__ = ["REPSDualLoss"]


def _group_mean(values: torch.Tensor, groups: torch.Tensor) -> torch.Tensor:
    """Each entry replaced by the mean of its group (differentiable)."""
    n_groups = int(groups.max()) + 1
    sums = torch.zeros(n_groups, dtype=values.dtype, device=values.device)
    sums = sums.index_add(0, groups, values)
    counts = torch.bincount(groups, minlength=n_groups).to(values.dtype)
    return (sums / counts)[groups]


class REPSDualLoss(KeyedLossModule):
    """The sample REPS dual ĝ(V, η_P) (the D_S step of the unified view).

    Args:
        value_network: V, a TensorDictModule writing ``state_value`` from the observation
            (``None`` with ``form="advantage"``).
        epsilon: the bound ε > 0 on D_S(μ‖q) (a schedulable buffer).
        initial_temperature: η_P at the start (> 0).
        learn_temperature: minimise over η_P too (REPS); ``False`` keeps η_P fixed, which
            is the penalised mirror-descent step with step size 1/η_P.
        discount: γ in δ̂; ``1.0`` is the average-reward form.
        form: ``"bellman"`` (δ̂ from r, V(s'), V(s)), ``"returns"`` (δ̂ = G − V(s),
            the episodic variant) or ``"advantage"`` (δ̂ = Â read from the batch).
        next_value: ``"sample"`` (the one sampled s' of each sample) or
            ``"state_action_mean"``: r + γV(s') averaged over the batch's samples with the
            same (observation, action), the empirical model's expectation. For discrete
            observations this removes the Jensen bias described above (the large-batch
            limit is then the exact REPS step); with continuous observations each group
            is one sample and it equals ``"sample"``.

    Outputs: ``loss_reps_dual`` (ĝ), ``temperature`` (η_P), ``kl`` (realised KL of the
    reweighted batch, to compare with ε), ``ess`` (effective sample size fraction),
    ``bellman_error_mean``.
    """

    OUTPUTS = ("loss_reps_dual", "temperature", "kl", "ess", "bellman_error_mean")

    @dataclass
    class _AcceptedKeys:
        """Keys read from the batch.

        Attributes:
            value: V's output key. Default ``"state_value"``.
            reward: read under ``"next"``. Default ``"reward"``.
            terminated: read under ``"next"``; V(s') is dropped where true.
            action: read with ``next_value="state_action_mean"`` to group samples.
            state_action_group: the groups, if already computed (see
                :meth:`state_action_groups`).
            return_to_go: G_i, read at the root (``form="returns"``).
            advantage: Â_i, read at the root (``form="advantage"``).
            value_features: φ(s) of a V linear in fixed features, if already computed
                (see :meth:`cache_value_features`).
        """

        value: NestedKey = "state_value"
        reward: NestedKey = "reward"
        terminated: NestedKey = "terminated"
        action: NestedKey = "action"
        state_action_group: NestedKey = "state_action_group"
        return_to_go: NestedKey = "return_to_go"
        advantage: NestedKey = "advantage"
        value_features: NestedKey = "value_features"

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys

    def __init__(
        self,
        value_network: TensorDictModule | None,
        *,
        epsilon: float = 0.5,
        initial_temperature: float = 1.0,
        learn_temperature: bool = True,
        discount: float = 1.0,
        form: str = "bellman",
        next_value: str = "sample",
    ) -> None:
        super().__init__()
        if form not in ("bellman", "returns", "advantage"):
            raise ValueError(f"form must be 'bellman', 'returns' or 'advantage', got {form!r}")
        if (value_network is None) != (form == "advantage"):
            raise ValueError("REPSDualLoss: form='advantage' takes value_network=None (Â "
                             f"is read from the batch); form={form!r} needs a value network")
        if form != "bellman" and next_value != "sample":
            raise ValueError("next_value='state_action_mean' averages r + γV(s'); it needs "
                             "form='bellman'")
        self.form = form
        if next_value not in ("sample", "state_action_mean"):
            raise ValueError(
                f"next_value must be 'sample' or 'state_action_mean', got {next_value!r}"
            )
        self.next_value = next_value
        check_positive("epsilon", epsilon)
        check_positive("initial_temperature", initial_temperature)
        if not 0.0 < discount <= 1.0:
            raise ValueError(f"discount must be in (0, 1], got {discount}")
        self.value_network = value_network
        self.discount = float(discount)
        self.register_coeff_buffer("epsilon", float(epsilon))
        log_t = torch.tensor(math.log(initial_temperature), dtype=torch.float64)
        if learn_temperature:
            self.log_temperature = torch.nn.Parameter(log_t)
        else:
            self.register_buffer("log_temperature", log_t)

    @property
    def temperature(self) -> torch.Tensor:
        """η_P = exp(log η_P) > 0."""
        return self.log_temperature.exp()

    def _default_in_keys(self) -> list[NestedKey]:
        if self.form == "advantage":
            return [self.tensor_keys.advantage]
        keys = list(self.value_network.in_keys)
        if self.form == "returns":
            return [*keys, self.tensor_keys.return_to_go]
        keys = [*keys, *[("next", k) for k in keys], ("next", self.tensor_keys.reward),
                ("next", self.tensor_keys.terminated)]
        if self.next_value == "state_action_mean":
            keys.append(self.tensor_keys.action)
        return keys

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        self._set_in_keys()

    def _fixed_features(self) -> tuple[torch.nn.Module, torch.nn.Module] | None:
        """(φ, head) when V(s) = head(φ(o)) with φ free of trainable parameters (a
        ``Sequential(features, head)`` on one input key, as
        :func:`~torchrl_mirror.objectives.features.linear_value_network` builds), else
        ``None``."""
        net = self.value_network
        module = getattr(net, "module", None)
        if net is None or len(net.in_keys) != 1 or not isinstance(module, torch.nn.Sequential):
            return None
        if len(module) != 2 or any(p.requires_grad for p in module[0].parameters()):
            return None
        return module[0], module[1]

    @torch.no_grad()
    def cache_value_features(self, tensordict: TensorDictBase) -> bool:
        """Write φ(s) (and φ(s') under ``"next"`` for ``form="bellman"``) into
        ``tensordict`` under ``tensor_keys.value_features``, so that every later
        evaluation of V on this batch is one product with the head's weights instead of
        a pass through φ: a dual solve evaluates V hundreds of times on one batch. Returns
        ``False`` (and writes nothing) unless V is linear in fixed features. The cache
        belongs to this batch: φ must not change while it is used.

        Example:
            >>> import torch
            >>> from tensordict import TensorDict
            >>> from torchrl_mirror.objectives import RandomFourierFeatures, linear_value_network
            >>> dual = REPSDualLoss(linear_value_network(RandomFourierFeatures(3, 8)))
            >>> batch = TensorDict({"observation": torch.randn(4, 3)}, [4])
            >>> dual.cache_value_features(batch), batch["value_features"].shape
            (True, torch.Size([4, 8]))
        """
        split = self._fixed_features()
        if split is None or self.form == "advantage":
            return False
        features, key, dtype = split[0], self.value_network.in_keys[0], self._value_dtype()
        nxt = tensordict.get("next", None)
        targets = [tensordict] + ([nxt] if self.form == "bellman" and nxt is not None else [])
        observations = [td.get(key, None) for td in targets]
        if any(o is None for o in observations):
            return False  # before any write: no half-filled cache
        for td, observation in zip(targets, observations, strict=True):
            if dtype is not None and observation.is_floating_point():
                observation = observation.to(dtype)
            td.set(self.tensor_keys.value_features, features(observation))
        return True

    def _value_dtype(self) -> torch.dtype | None:
        """V's parameter dtype (a float64 V for precise duals reads float32 inputs)."""
        return next((p.dtype for p in self.value_network.parameters()), None)

    def _value(self, tensordict: TensorDictBase) -> torch.Tensor:
        cached = tensordict.get(self.tensor_keys.value_features, None)
        if cached is not None:
            split = self._fixed_features()
            if split is not None:
                return split[1](cached).reshape(-1)
        inputs = tensordict.select(*self.value_network.in_keys, strict=False).copy()
        missing = [k for k in self.value_network.in_keys if k not in inputs.keys(True)]
        if missing:
            raise KeyError(f"REPSDualLoss: the batch has no value input {missing[0]!r}")
        dtype = self._value_dtype()
        if dtype is not None:  # a float64 V (precise duals) reads float32 observations
            inputs = inputs.apply(lambda t: t.to(dtype) if t.is_floating_point() else t)
        values = self.value_network(inputs).get(self.tensor_keys.value, None)
        if values is None:
            raise KeyError(
                f"REPSDualLoss: the value network wrote no {self.tensor_keys.value!r} (it "
                f"writes {self.value_network.out_keys}); set the key with .set_keys(value=...)"
            )
        return values.reshape(-1)

    def bellman_error(self, tensordict: TensorDictBase) -> torch.Tensor:
        """δ̂_i = r_i + γ V(s'_i) − V(s_i) (``form="returns"``: G_i − V(s_i)), shape [N],
        differentiable in V."""
        if self.form == "advantage":
            advantage = tensordict.get(self.tensor_keys.advantage, None)
            if advantage is None:
                raise KeyError("REPSDualLoss(form='advantage'): the batch has no "
                               f"{self.tensor_keys.advantage!r}")
            delta = advantage.reshape(-1).detach().double()
            if not torch.isfinite(delta).all():
                raise ValueError("REPSDualLoss: non-finite advantages")
            return delta
        if self.form == "returns":
            returns = tensordict.get(self.tensor_keys.return_to_go, None)
            if returns is None:
                raise KeyError("REPSDualLoss(form='returns'): the batch has no "
                               f"{self.tensor_keys.return_to_go!r}")
            value = self._value(tensordict)
            delta = returns.reshape(-1).to(value.dtype) - value
            if not torch.isfinite(delta).all():
                raise ValueError("REPSDualLoss: non-finite returns or values")
            return delta
        nxt = tensordict.get("next", None)
        if nxt is None or nxt.get(self.tensor_keys.reward, None) is None:
            raise KeyError(f"REPSDualLoss: the batch has no ('next', {self.tensor_keys.reward!r})")
        reward = nxt.get(self.tensor_keys.reward).reshape(-1)
        next_value = self._value(nxt)
        terminated = nxt.get(self.tensor_keys.terminated, None)
        if terminated is not None:
            next_value = next_value * (~terminated.reshape(-1).bool()).to(next_value.dtype)
        target = reward.to(next_value.dtype) + self.discount * next_value
        if self.next_value == "state_action_mean":
            target = _group_mean(target, self.state_action_groups(tensordict))
        delta = target - self._value(tensordict)
        if not torch.isfinite(delta).all():
            raise ValueError("REPSDualLoss: non-finite Bellman errors (check rewards and V)")
        return delta

    def state_action_groups(self, tensordict: TensorDictBase) -> torch.Tensor:
        """Index of each sample's (observation, action) among the batch's distinct pairs.
        Read from the batch's ``state_action_group`` key when present (store it there to
        compute it once per batch, as ``MirrorDescent`` does)."""
        cached = tensordict.get(self.tensor_keys.state_action_group, None)
        if cached is not None:
            return cached.reshape(-1)
        columns = [tensordict.get(k) for k in self.value_network.in_keys]
        columns.append(tensordict.get(self.tensor_keys.action))
        n = tensordict.numel()
        rows = torch.cat([c.reshape(n, -1).to(torch.float64) for c in columns], -1)
        return torch.unique(rows, dim=0, return_inverse=True)[1]

    def dual(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, RepsDualExtras]:
        """(ĝ, extras) on the batch."""
        return self._dual(self.bellman_error(tensordict))

    def _dual(self, delta: torch.Tensor) -> tuple[torch.Tensor, RepsDualExtras]:
        delta = delta.double()  # float64: the weights exp(δ/η_P) span many decades
        return reps_dual(delta, self.temperature.double(), self.epsilon.double())

    @torch.no_grad()
    def set_temperature(self, temperature: float) -> None:
        """Set η_P (> 0), e.g. to warm-start or project the dual."""
        check_positive("temperature", temperature)
        self.log_temperature.copy_(torch.tensor(math.log(temperature), dtype=torch.float64))

    @torch.no_grad()
    def weights(self, tensordict: TensorDictBase) -> torch.Tensor:
        """Normalised weights w_i / Σ w of the reweighted distribution, shape [N]."""
        return self.dual(tensordict)[1].weights

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        delta = self.bellman_error(tensordict)
        value, extras = self._dual(delta)
        values = {
            "loss_reps_dual": value,
            "temperature": self.temperature.detach(),
            "kl": extras.kl,
            "ess": extras.ess,
            "bellman_error_mean": delta.detach().mean(),
        }
        return self._outputs(values)
