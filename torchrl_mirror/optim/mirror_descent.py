r"""Mirror descent on a TorchRL policy (seed eq. 24): μ_{k+1} = argmax ρ(μ) − D(μ‖μ_k)/η.

Three ways to take the step from a batch collected by π_k, each matching one algorithm:

* ``TrustRegion`` — TRPO (eq. 42): maximise the surrogate subject to Ê KL ≤ δ. Natural
  gradient s = F⁻¹g by conjugate gradient on Fisher-vector products (Hessian-vector
  products of the mean KL), step β = √(2δ / sᵀFs), then a backtracking line search that
  accepts a step only if the surrogate improved, the KL (in the configured direction) is
  within δ and both are finite; otherwise every parameter is restored exactly.
* ``Proximal`` — MDPO: K epochs of minibatch steps of a torch optimizer on
  −surrogate + D/η, with D a :class:`~torchrl_mirror.objectives.ConditionalDivergenceLoss`
  whose ``coeff`` is 1/η.
* ``ClosedForm`` — REPS (eq. 32): minimise the REPS dual over (V, η_P) with L-BFGS, then
  fit the policy by weighted maximum likelihood onto the dual's weights.

:class:`MirrorDescent` holds one of them (``mode=``) with ``step(batch)``,
``state_dict()`` and ``load_state_dict()``; every step returns a TensorDict of detached
diagnostics.

Example:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from tensordict.nn import TensorDictModule
    >>> from torchrl.envs.utils import ExplorationType, set_exploration_type
    >>> from torchrl.modules import ProbabilisticActor
    >>> from torchrl_mirror.objectives import ConditionalDivergenceLoss, SurrogateLoss
    >>> torch.manual_seed(0)  # doctest: +ELLIPSIS
    <...>
    >>> actor = ProbabilisticActor(
    ...     TensorDictModule(torch.nn.Linear(4, 3), ["observation"], ["logits"]),
    ...     in_keys=["logits"], distribution_class=torch.distributions.Categorical,
    ...     return_log_prob=True)
    >>> with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
    ...     batch = actor(TensorDict({"observation": torch.randn(256, 4)}, [256]))
    >>> batch["advantage"] = torch.randn(256, 1)
    >>> md = MirrorDescent(SurrogateLoss(actor), ConditionalDivergenceLoss(actor),
    ...                    mode="trust_region", max_kl=0.01)
    >>> info = md.step(batch)
    >>> bool(info["accepted"]) and float(info["kl"]) <= 0.01
    True
"""

from __future__ import annotations

import copy
import math
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import torch
from tensordict import TensorDict, TensorDictBase
from torch.nn.utils import parameters_to_vector, vector_to_parameters

from torchrl_mirror.objectives import (
    ConditionalDivergenceLoss,
    REPSDualLoss,
    SurrogateLoss,
)
from torchrl_mirror.objectives.common import check_positive
from torchrl_mirror.optim.conjugate_gradient import conjugate_gradient
from torchrl_mirror.optim.fisher import flat_grad, kl_hessian_vector_product

__all__ = ["MirrorDescent", "TrustRegion", "Proximal", "ClosedForm", "MODES"]

MODES = ("trust_region", "proximal", "closed_form")


def _actor_parameters(loss) -> list[torch.nn.Parameter]:
    return [p for p in loss.actor_network_params.values(True, True) if p.requires_grad]


def _minibatches(batch: TensorDictBase, size: int | None, generator: torch.Generator):
    flat = batch.reshape(-1)
    if size is None or size >= flat.numel():
        yield flat
        return
    order = torch.randperm(flat.numel(), generator=generator)
    for start in range(0, flat.numel(), size):
        yield flat[order[start : start + size]]


@dataclass
class TrustRegion:
    """TRPO's trust-region step (Schulman et al. 2015).

    Args:
        max_kl: δ > 0, the bound on the mean KL.
        cg_iterations: conjugate-gradient iterations (Fisher-vector products).
        cg_damping: λ added to F (F + λI), ≥ 0.
        cg_residual_tol: CG stops when ‖r‖² is below this.
        backtrack_ratio: the line search shrinks the step by this factor, in (0, 1).
        max_backtracks: line-search trials.
        accept_ratio: also require actual ≥ accept_ratio · expected improvement (≥ 0).
    """

    max_kl: float = 0.01
    cg_iterations: int = 10
    cg_damping: float = 0.1
    cg_residual_tol: float = 1e-10
    backtrack_ratio: float = 0.8
    max_backtracks: int = 10
    accept_ratio: float = 0.0

    def __post_init__(self) -> None:
        check_positive("max_kl", self.max_kl)
        check_positive("cg_iterations", self.cg_iterations)
        check_positive("max_backtracks", self.max_backtracks)
        if not (self.cg_damping >= 0 and math.isfinite(self.cg_damping)):
            raise ValueError(f"cg_damping must be ≥ 0, got {self.cg_damping}")
        if not 0 < self.backtrack_ratio < 1:
            raise ValueError(f"backtrack_ratio must be in (0, 1), got {self.backtrack_ratio}")
        if not self.accept_ratio >= 0:
            raise ValueError(f"accept_ratio must be ≥ 0, got {self.accept_ratio}")

    def step(
        self, surrogate: SurrogateLoss, divergence: ConditionalDivergenceLoss, batch
    ) -> TensorDict:
        params = _actor_parameters(surrogate)
        theta_old = parameters_to_vector(params).detach().clone()

        def evaluate() -> tuple[float, float]:
            with torch.no_grad():
                surr = surrogate.per_example(batch)[0].mean().item()
                kl = divergence.divergence(batch).mean().item()
            return surr, kl

        # 1. g = ∇ surrogate and the Fisher-vector product at θ_old
        surr_value = surrogate.per_example(batch)[0].mean()
        surr_old = surr_value.item()
        g = flat_grad(surr_value, params)
        Fv = kl_hessian_vector_product(divergence.divergence(batch).mean(), params,
                                       self.cg_damping)
        # 2. s = F⁻¹ g, β = √(2δ / sᵀFs)
        s, cg = conjugate_gradient(Fv, g, self.cg_iterations, self.cg_residual_tol)
        sFs = (s @ Fv(s)).item()
        expected_full = float("nan")
        status, backtracks, kl_new, surr_new = "non_finite_direction", 0, 0.0, surr_old
        accepted = False
        beta = math.sqrt(2 * self.max_kl / sFs) if sFs > 0 and math.isfinite(sFs) else 0.0
        if beta > 0 and torch.isfinite(s).all() and math.isfinite(surr_old):
            full_step = beta * s
            expected_full = (g @ full_step).item()
            status = "line_search_failed"
            # 3. backtracking line search
            for backtracks in range(self.max_backtracks):  # noqa: B007
                fraction = self.backtrack_ratio**backtracks
                vector_to_parameters(theta_old + fraction * full_step, params)
                surr_new, kl_new = evaluate()
                improvement = surr_new - surr_old
                if (
                    math.isfinite(surr_new)
                    and math.isfinite(kl_new)
                    and kl_new <= self.max_kl
                    and improvement > 0
                    and improvement >= self.accept_ratio * fraction * expected_full
                ):
                    accepted, status = True, "accepted"
                    break
        if not accepted:
            vector_to_parameters(theta_old, params)  # bit-for-bit restore
            surr_new, kl_new = surr_old, 0.0
        fraction = self.backtrack_ratio**backtracks if accepted else 0.0
        return TensorDict(
            {
                "accepted": torch.tensor(accepted),
                "kl": torch.tensor(kl_new),
                "surrogate_before": torch.tensor(surr_old),
                "surrogate_after": torch.tensor(surr_new),
                "expected_improvement": torch.tensor(fraction * expected_full
                                                     if accepted else float("nan")),
                "actual_improvement": torch.tensor(surr_new - surr_old),
                "backtracks": torch.tensor(backtracks if accepted else self.max_backtracks),
                "cg_residual": torch.tensor(cg.residual),
                "cg_iterations": torch.tensor(cg.iterations),
                "step_scale": torch.tensor(beta * fraction),
                "status": torch.tensor(_STATUS.index(status)),
            },
            batch_size=[],
        )


_STATUS = ("accepted", "line_search_failed", "non_finite_direction")


@dataclass
class Proximal:
    """MDPO's proximal step: ``epochs`` passes of minibatch steps of a torch optimizer on
    −surrogate + coeff · D, with coeff = 1/η the divergence loss's own coefficient.

    Args:
        lr: learning rate of the default Adam optimizer.
        epochs: passes over the batch (MDPO: m = 10 steps per iteration).
        minibatch_size: rows per minibatch (``None``: the whole batch).
        seed: seed of the minibatch shuffling.
    """

    lr: float = 3e-4
    epochs: int = 10
    minibatch_size: int | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        check_positive("lr", self.lr)
        check_positive("epochs", self.epochs)
        if self.minibatch_size is not None:
            check_positive("minibatch_size", self.minibatch_size)


@dataclass
class ClosedForm:
    """REPS's step: minimise the dual ĝ(V, η_P), then fit by weighted maximum likelihood.

    Args:
        fit_lr: learning rate of the Adam fit of the policy.
        fit_steps: gradient steps of the weighted maximum-likelihood fit.
        dual_iterations: L-BFGS iterations on V in each round.
        dual_rounds: rounds of (η_P by bisection, V by L-BFGS) when η_P is learned.
        min_ess: warn (``RuntimeWarning``) when the weights' effective sample size falls
            below this fraction of the batch (one sample dominating the fit).
    """

    dual_iterations: int = 100
    fit_lr: float = 1e-2
    fit_steps: int = 200
    dual_rounds: int = 4
    min_ess: float = 0.01

    def __post_init__(self) -> None:
        check_positive("dual_iterations", self.dual_iterations)
        check_positive("fit_lr", self.fit_lr)
        check_positive("fit_steps", self.fit_steps)
        check_positive("dual_rounds", self.dual_rounds)
        if not 0 <= self.min_ess <= 1:
            raise ValueError(f"min_ess must be in [0, 1], got {self.min_ess}")


def _solve_reps_dual(dual: REPSDualLoss, batch, config: ClosedForm) -> dict:
    """Minimise the jointly convex ĝ over (V, η_P): ``dual_rounds`` rounds of block
    coordinates — η_P by bisection on its optimality condition ∂ĝ/∂η_P = ε − KL(w) = 0
    (V fixed), then V by L-BFGS (η_P fixed) — as a safe start for a joint L-BFGS, and a
    last bisection on η_P. The realised KL is therefore ε whenever the batch can reach
    it, and never NaN: a non-finite L-BFGS result is undone."""
    learn_temperature = isinstance(dual.log_temperature, torch.nn.Parameter)
    epsilon = float(dual.epsilon)
    value_params = ([] if dual.value_network is None else
                    [p for p in dual.value_network.parameters() if p.requires_grad])
    restored = False
    # rounds of (η_P | V) then (V | η_P): a safe start for the joint solve
    for _ in range(config.dual_rounds if learn_temperature else 1):
        if learn_temperature:
            _bisect_temperature(dual, batch, epsilon)
        if not value_params or not _lbfgs(dual, batch, value_params, config.dual_iterations):
            restored = bool(value_params)
            break
    if learn_temperature and value_params and not restored:  # then (V, η_P) jointly
        restored = not _lbfgs(dual, batch, [*value_params, dual.log_temperature],
                              config.dual_iterations)
    if learn_temperature:
        _bisect_temperature(dual, batch, epsilon)
    with torch.no_grad():
        value, extras = dual.dual(batch)
    return {"value": value, "extras": extras, "restored": restored}


def _lbfgs(dual: REPSDualLoss, batch, params: list, iterations: int) -> bool:
    """L-BFGS on ĝ over ``params``; a non-finite result is undone (returns False)."""
    saved = [p.detach().clone() for p in params]
    lbfgs = torch.optim.LBFGS(params, lr=1.0, max_iter=iterations, line_search_fn="strong_wolfe",
                              tolerance_grad=1e-10, tolerance_change=1e-12)

    def closure():
        lbfgs.zero_grad()
        value = dual(batch)["loss_reps_dual"]
        value.backward()
        return value

    try:
        lbfgs.step(closure)
        with torch.no_grad():
            finite = math.isfinite(dual.dual(batch)[0].item())
    except ValueError:  # non-finite Bellman errors along the line search
        finite = False
    if not finite:
        with torch.no_grad():
            for p, s in zip(params, saved, strict=True):
                p.copy_(s)
    return finite


@torch.no_grad()
def _bisect_temperature(dual: REPSDualLoss, batch, epsilon: float) -> None:
    """The η_P with realised KL(w_η‖uniform) = ε (V fixed), to a relative 1e-9; KL falls
    monotonically in η_P. If no η_P reaches ε (ties, or ε ≥ the largest KL the batch
    allows) the smallest η_P of the search, 1e-12 of the spread of δ̂, is kept."""
    delta = dual.bellman_error(batch).double()
    n = delta.numel()
    spread = float(delta.max() - delta.min())
    if not spread > 0:  # every weight is 1/N whatever η_P
        return

    def kl_at(log_t: float) -> float:
        w = torch.softmax(delta / math.exp(log_t), 0)
        return float((w * torch.log(w * n).where(w > 0, torch.zeros_like(w))).sum())

    lo, hi = math.log(spread) - 28.0, math.log(spread) + 12.0  # KL(hi) ≈ 0
    if kl_at(lo) <= epsilon:
        dual.set_temperature(math.exp(lo))
        return
    for _ in range(64):
        mid = 0.5 * (lo + hi)
        if kl_at(mid) <= epsilon:
            hi = mid
        else:
            lo = mid
    dual.set_temperature(math.exp(hi))  # the side where KL ≤ ε


class MirrorDescent:
    """Mirror descent on a TorchRL policy, in one of three modes (see the module doc).

    Args:
        surrogate: :class:`SurrogateLoss` of the actor (trust_region, proximal; for
            closed_form it supplies the actor and the action key).
        divergence: :class:`ConditionalDivergenceLoss` of the same actor (trust_region:
            the KL that is bounded and whose Hessian is the metric; proximal: the penalty).
        mode: ``"trust_region"``, ``"proximal"`` or ``"closed_form"``.
        dual: :class:`REPSDualLoss` (closed_form only).
        optimizer: a torch optimizer over the actor's parameters (proximal, closed_form's
            fit); Adam with the mode's learning rate by default.
        **settings: the fields of :class:`TrustRegion`, :class:`Proximal` or
            :class:`ClosedForm`; an unknown name raises ``TypeError``.
    """

    def __init__(
        self,
        surrogate: SurrogateLoss,
        divergence: ConditionalDivergenceLoss | None = None,
        *,
        mode: str = "trust_region",
        dual: REPSDualLoss | None = None,
        optimizer: torch.optim.Optimizer | None = None,
        **settings,
    ) -> None:
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        if mode in ("trust_region", "proximal") and divergence is None:
            raise ValueError(f"mode={mode!r} needs a ConditionalDivergenceLoss (divergence=)")
        if mode == "closed_form" and dual is None:
            raise ValueError("mode='closed_form' needs a REPSDualLoss (dual=)")
        if divergence is not None:
            shared = {id(p) for p in _actor_parameters(surrogate)}
            if shared != {id(p) for p in _actor_parameters(divergence)}:
                raise ValueError("surrogate and divergence must be losses of the same actor")
        config_class = {"trust_region": TrustRegion, "proximal": Proximal,
                        "closed_form": ClosedForm}[mode]
        self.config = config_class(**settings)
        self.mode = mode
        self.surrogate, self.divergence, self.dual = surrogate, divergence, dual
        self.iteration = 0
        self.optimizer = optimizer
        if optimizer is None and mode == "proximal":
            self.optimizer = torch.optim.Adam(_actor_parameters(surrogate), lr=self.config.lr)
        if optimizer is None and mode == "closed_form":
            self.optimizer = torch.optim.Adam(
                _actor_parameters(surrogate), lr=self.config.fit_lr
            )
        self._generator = torch.Generator().manual_seed(getattr(self.config, "seed", 0))

    # ------------------------------------------------------------------ steps
    def step(self, batch: TensorDictBase) -> TensorDict:
        """Take one mirror-descent step from the batch; return detached diagnostics."""
        if self.mode == "trust_region":
            info = self.config.step(self.surrogate, self.divergence, batch)
        elif self.mode == "proximal":
            info = self._proximal_step(batch)
        else:
            info = self._closed_form_step(batch)
        self.iteration += 1
        info["iteration"] = torch.tensor(self.iteration)
        return info

    def _proximal_step(self, batch: TensorDictBase) -> TensorDict:
        with torch.no_grad():
            before = self.surrogate.per_example(batch)[0].mean().item()
        last = torch.tensor(float("nan"))
        for _ in range(self.config.epochs):
            for minibatch in _minibatches(batch, self.config.minibatch_size, self._generator):
                loss = (
                    self.surrogate(minibatch)["loss_surrogate"]
                    + self.divergence(minibatch)["loss_conditional_divergence"]
                )
                if not torch.isfinite(loss):
                    raise FloatingPointError(
                        "MirrorDescent(proximal): the loss became non-finite; lower lr"
                    )
                self.optimizer.zero_grad()
                loss.backward()
                self.optimizer.step()
                last = loss.detach()
        with torch.no_grad():
            after = self.surrogate.per_example(batch)[0].mean().item()
            kl = self.divergence.divergence(batch).mean().item()
        return TensorDict(
            {
                "loss": last,
                "kl": torch.tensor(kl),
                "surrogate_before": torch.tensor(before),
                "surrogate_after": torch.tensor(after),
                "actual_improvement": torch.tensor(after - before),
            },
            batch_size=[],
        )

    def _closed_form_step(self, batch: TensorDictBase) -> TensorDict:
        flat = batch.reshape(-1)
        if self.dual.next_value == "state_action_mean":  # the groups do not depend on V
            flat = flat.clone(False)
            flat.set(self.dual.tensor_keys.state_action_group,
                     self.dual.state_action_groups(flat))
        solved = _solve_reps_dual(self.dual, flat, self.config)
        extras = solved["extras"]
        ess = extras.ess.item()
        if ess < self.config.min_ess:
            warnings.warn(
                f"REPS: effective sample size {ess * flat.numel():.1f} of {flat.numel()} "
                f"samples ({ess:.2%} < min_ess={self.config.min_ess:.2%}): a few samples "
                "dominate the weights; lower epsilon or collect more frames per batch",
                RuntimeWarning, stacklevel=3,
            )
        weights = extras.weights
        action = flat.get(self.surrogate.tensor_keys.action)
        params = _actor_parameters(self.surrogate)
        theta_old = parameters_to_vector(params).detach().clone()
        nll = torch.tensor(float("nan"))
        for _ in range(self.config.fit_steps):
            dist = self.surrogate.current_dist(flat)
            log_prob = self.surrogate.per_state(dist.log_prob(action), flat)
            nll = -(weights.to(log_prob.dtype) * log_prob).sum()
            if not torch.isfinite(nll):  # never hand a NaN policy to the collector
                vector_to_parameters(theta_old, params)
                raise FloatingPointError(
                    "MirrorDescent(closed_form): the weighted maximum-likelihood fit became "
                    "non-finite; the policy was restored; lower fit_lr"
                )
            self.optimizer.zero_grad()
            nll.backward()
            self.optimizer.step()
        return TensorDict(
            {
                "dual": solved["value"].detach(),
                "temperature": self.dual.temperature.detach(),
                "kl": extras.kl,
                "ess": extras.ess,
                "weighted_nll": nll.detach(),
                "restored": torch.tensor(solved["restored"]),
            },
            batch_size=[],
        )

    # ------------------------------------------------------------------ state
    def state_dict(self) -> dict:
        """Mode, settings, iteration count and the inner optimizer's state."""
        return {
            "mode": self.mode,
            "config": asdict(self.config),
            "iteration": self.iteration,
            "optimizer": copy.deepcopy(self.optimizer.state_dict())
            if self.optimizer is not None
            else None,
            "generator": self._generator.get_state(),
        }

    def load_state_dict(self, state: dict) -> None:
        if state["mode"] != self.mode:
            raise ValueError(f"state_dict is for mode {state['mode']!r}, not {self.mode!r}")
        self.config = type(self.config)(**state["config"])
        self.iteration = int(state["iteration"])
        if state["optimizer"] is not None and self.optimizer is not None:
            self.optimizer.load_state_dict(state["optimizer"])
        self._generator.set_state(state["generator"])

    def parameters(self) -> Sequence[torch.nn.Parameter]:
        """The actor's parameters this optimizer moves."""
        return _actor_parameters(self.surrogate)
