r"""Finite average-reward MDPs with a known model.

A :class:`FiniteMDP` holds a transition tensor ``P[x, a, y] = P(y | x, a)`` and a reward
table ``r[x, a]`` in float64. It evaluates any stationary policy exactly (stationary
distribution, average reward and bias from the Poisson equation, report eqs. 1–8) and
solves the average-reward linear program over the polytope Δ of stationary state-action
distributions (report eqs. 3–4) with scipy's HiGHS.

Everything is a torch tensor so that autograd can differentiate the exact average reward
with respect to a policy (seed Lemma 2, eq. 11).

Example:
    >>> import torch
    >>> from torchrl_mirror.exact import FiniteMDP
    >>> mdp = FiniteMDP.river_swim(n_states=6)
    >>> uniform = torch.full((6, 2), 0.5, dtype=torch.float64)
    >>> ev = mdp.evaluate(uniform)
    >>> bool(abs(ev.mu.sum() - 1) < 1e-12)
    True
    >>> opt = mdp.solve()
    >>> bool(opt.rho > ev.rho)
    True
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import torch

__all__ = ["FiniteMDP", "PolicyEvaluation", "LPSolution"]

_DTYPE = torch.float64
_ROW_SUM_TOL = 1e-9
_NOT_UNICHAIN = (
    "policy does not induce a unique stationary distribution "
    "(its Markov chain has more than one recurrent class)"
)


def _as_float64(name: str, value) -> torch.Tensor:
    if isinstance(value, torch.Tensor):
        return value.detach().to(_DTYPE).clone()
    try:
        return torch.as_tensor(np.asarray(value, dtype=np.float64), dtype=_DTYPE).clone()
    except (TypeError, ValueError) as err:
        raise ValueError(f"{name} must be a numeric array, got {type(value).__name__}") from err


@dataclass(frozen=True)
class PolicyEvaluation:
    r"""Exact average-reward evaluation of one stationary policy.

    Attributes:
        rho: average reward ρ(π) = ⟨μ_π, r⟩ (report eq. 2), a 0-d tensor.
        mu: stationary state-action distribution μ_π = ν_π π, shape [X, A].
        nu: stationary state distribution ν_π, shape [X].
        bias: the bias (average-reward value) h = V^π of report eq. 5, normalised so that
            ⟨ν_π, h⟩ = 0, shape [X].
        q: Q^π(x, a) = r(x, a) − ρ + Σ_y P(y|x, a) h(y) (report eq. 7), shape [X, A].
        advantage: A^π = Q^π − h (report eq. 8), shape [X, A].
    """

    rho: torch.Tensor
    mu: torch.Tensor
    nu: torch.Tensor
    bias: torch.Tensor
    q: torch.Tensor
    advantage: torch.Tensor


@dataclass(frozen=True)
class LPSolution:
    r"""Optimum of the average-reward linear program max_{μ∈Δ} ⟨μ, r⟩ (report eq. 4).

    Attributes:
        rho: optimal average reward ρ*, recomputed by exact evaluation of ``pi``.
        mu: an optimal stationary state-action distribution, shape [X, A].
        pi: a deterministic optimal policy (one-hot rows), shape [X, A].
        bias: optimal bias V from the dual LP ``min ρ s.t. ρ + V(x) ≥ r(x,a) + P V``.
        primal_value: ⟨μ, r⟩ as returned by the primal LP.
        dual_value: ρ as returned by the dual LP.
    """

    rho: torch.Tensor
    mu: torch.Tensor
    pi: torch.Tensor
    bias: torch.Tensor
    primal_value: float
    dual_value: float


class FiniteMDP:
    r"""A finite average-reward MDP with known transitions and rewards.

    Args:
        P: transition probabilities ``P[x, a, y] = P(y | x, a)``, shape [X, A, X]; every
            row ``P[x, a, :]`` must be non-negative and sum to 1 (within 1e-9).
        r: rewards ``r[x, a]``, shape [X, A], finite.

    The paper's assumption (Neu et al. 2017) is that every policy induces a unique
    stationary distribution. It is checked for each policy that is evaluated: a policy
    whose chain has several recurrent classes raises ``ValueError``.

    Example:
        >>> import torch
        >>> P = torch.tensor([[[0.9, 0.1], [0.1, 0.9]], [[0.5, 0.5], [0.2, 0.8]]],
        ...                  dtype=torch.float64)
        >>> r = torch.tensor([[0.0, 1.0], [1.0, 0.0]])
        >>> mdp = FiniteMDP(P, r)
        >>> mdp.n_states, mdp.n_actions
        (2, 2)
    """

    def __init__(self, P, r) -> None:
        low_precision = isinstance(P, torch.Tensor) and P.dtype != _DTYPE
        low_precision |= isinstance(P, np.ndarray) and P.dtype != np.float64
        P = _as_float64("P", P)
        r = _as_float64("r", r)
        if P.ndim != 3 or P.shape[0] != P.shape[2]:
            raise ValueError(f"P must have shape [X, A, X], got {tuple(P.shape)}")
        if P.shape[0] == 0 or P.shape[1] == 0:
            raise ValueError(f"P must have at least one state and one action, got {tuple(P.shape)}")
        if r.shape != P.shape[:2]:
            raise ValueError(
                f"r must have shape [X, A] = {tuple(P.shape[:2])} to match P, got {tuple(r.shape)}"
            )
        if not torch.isfinite(P).all():
            raise ValueError("P has non-finite entries")
        if (P < 0).any():
            x, a, y = (int(i) for i in (P < 0).nonzero()[0])
            raise ValueError(f"P has negative entries, e.g. P[{x}, {a}, {y}] = {P[x, a, y].item()}")
        row_error = (P.sum(-1) - 1).abs()
        if (row_error > _ROW_SUM_TOL).any():
            x, a = (int(i) for i in (row_error > _ROW_SUM_TOL).nonzero()[0])
            raise ValueError(
                f"P rows must sum to 1 within {_ROW_SUM_TOL:g}: "
                f"sum(P[{x}, {a}, :]) = {P[x, a].sum().item():.12g}"
                + (" (P was not float64: build it in float64)" if low_precision else "")
            )
        if not torch.isfinite(r).all():
            raise ValueError("r has non-finite entries (NaN or inf)")
        self.P = P
        self.r = r

    # ------------------------------------------------------------------ builders
    @classmethod
    def garnet(
        cls,
        n_states: int,
        n_actions: int,
        branching: int,
        seed: int,
        teleport: float = 0.05,
    ) -> FiniteMDP:
        r"""A random Garnet MDP (Archibald et al. 1995).

        Each (x, a) moves to ``branching`` distinct states drawn uniformly, with
        probabilities given by uniform random cuts of [0, 1]; rewards are uniform on [0, 1].
        A uniform teleport with probability ``teleport`` is mixed in,
        ``P ← (1 − ε) P + ε/X``, which makes every policy ergodic.

        Example:
            >>> mdp = FiniteMDP.garnet(10, 3, branching=2, seed=0)
            >>> tuple(mdp.P.shape)
            (10, 3, 10)
        """
        for name, value in (("n_states", n_states), ("n_actions", n_actions),
                            ("branching", branching)):
            if not isinstance(value, (int, np.integer)) or isinstance(value, bool):
                raise ValueError(f"{name} must be an integer, got {value!r}")
        if n_states < 1 or n_actions < 1:
            raise ValueError(f"n_states and n_actions must be ≥ 1, got {n_states}, {n_actions}")
        if not 1 <= branching <= n_states:
            raise ValueError(f"branching must be in [1, n_states={n_states}], got {branching}")
        if not 0.0 <= teleport <= 1.0:
            raise ValueError(f"teleport must be in [0, 1], got {teleport}")
        rng = np.random.default_rng(seed)
        P = np.zeros((n_states, n_actions, n_states))
        for x in range(n_states):
            for a in range(n_actions):
                targets = rng.choice(n_states, size=branching, replace=False)
                cuts = np.sort(rng.uniform(size=branching - 1))
                P[x, a, targets] = np.diff(np.concatenate([[0.0], cuts, [1.0]]))
        P = (1.0 - teleport) * P + teleport / n_states
        r = rng.uniform(size=(n_states, n_actions))
        return cls(P, r)

    @classmethod
    def river_swim(cls, n_states: int = 6) -> FiniteMDP:
        r"""RiverSwim (Strehl & Littman 2008): action 0 swims left (deterministic), action 1
        swims right against the current. r(0, left) = 0.005, r(X−1, right) = 1.

        Example:
            >>> FiniteMDP.river_swim(4).r[-1, 1].item()
            1.0
        """
        if not isinstance(n_states, (int, np.integer)) or isinstance(n_states, bool):
            raise ValueError(f"n_states must be an integer, got {n_states!r}")
        if n_states < 2:
            raise ValueError(f"river_swim needs n_states ≥ 2, got {n_states}")
        if n_states > 15:
            warnings.warn(
                f"river_swim(n_states={n_states}): hitting times grow like 7^n, so the "
                "average-reward bias of near-optimal policies outgrows float64 beyond about "
                "15 states; exact solvers may raise RuntimeError at large step sizes",
                stacklevel=2,
            )
        X = n_states
        P = np.zeros((X, 2, X))
        for x in range(X):
            P[x, 0, max(x - 1, 0)] = 1.0
        P[0, 1, 0], P[0, 1, 1] = 0.4, 0.6
        for x in range(1, X - 1):
            P[x, 1, x - 1], P[x, 1, x], P[x, 1, x + 1] = 0.05, 0.6, 0.35
        P[X - 1, 1, X - 2], P[X - 1, 1, X - 1] = 0.4, 0.6
        r = np.zeros((X, 2))
        r[0, 0] = 0.005
        r[X - 1, 1] = 1.0
        return cls(P, r)

    # ------------------------------------------------------------------ basics
    @property
    def n_states(self) -> int:
        return self.P.shape[0]

    @property
    def n_actions(self) -> int:
        return self.P.shape[1]

    def uniform_policy(self) -> torch.Tensor:
        """The uniform policy, shape [X, A]."""
        return torch.full((self.n_states, self.n_actions), 1.0 / self.n_actions, dtype=_DTYPE)

    def check_policy(self, pi: torch.Tensor) -> torch.Tensor:
        """Return ``pi`` as float64 after checking shape, sign, finiteness and row sums.

        Rows must sum to 1 within 1e-9. A lower-precision policy (a float32 softmax, say)
        is accepted within 1e-5 and renormalised in float64. Gradients flow through.
        """
        low_precision = isinstance(pi, torch.Tensor) and pi.dtype != _DTYPE
        pi = pi.to(_DTYPE) if isinstance(pi, torch.Tensor) else _as_float64("pi", pi)
        if pi.shape != (self.n_states, self.n_actions):
            raise ValueError(
                f"policy must have shape [X, A] = {(self.n_states, self.n_actions)}, "
                f"got {tuple(pi.shape)}"
            )
        if not torch.isfinite(pi).all():
            raise ValueError("policy has non-finite entries")
        if (pi < 0).any():
            raise ValueError("policy has negative entries")
        row_error = (pi.sum(-1) - 1).abs().max().item()
        tolerance = 1e-5 if low_precision else _ROW_SUM_TOL
        if row_error > tolerance:
            raise ValueError(
                f"policy rows must sum to 1 within {tolerance:g} (max error {row_error:.3g})"
            )
        if low_precision:
            pi = pi / pi.sum(-1, keepdim=True)
        return pi

    def transition_matrix(self, pi: torch.Tensor) -> torch.Tensor:
        """State-to-state kernel P_π(x, y) = Σ_a π(a|x) P(y|x, a), shape [X, X]."""
        return torch.einsum("xa,xay->xy", pi, self.P)

    def next_value(self, values: torch.Tensor) -> torch.Tensor:
        """(P V)(x, a) = Σ_y P(y|x, a) V(y), shape [X, A]."""
        return torch.einsum("xay,y->xa", self.P, values)

    def bellman_error(self, values: torch.Tensor) -> torch.Tensor:
        """δ_V(x, a) = r(x, a) + Σ_y P(y|x, a) V(y) − V(x), shape [X, A]."""
        return self.r + self.next_value(values) - values[:, None]

    # ------------------------------------------------------------------ evaluation
    def _poisson_matrix(self, P_pi: torch.Tensor) -> torch.Tensor:
        """M = [[I − P_π, 1], [e_0ᵀ, 0]]: M [h; ρ] = [r_π; 0] is the Poisson equation with
        h(x0) = 0, and Mᵀ [ν; c] = [0; 1] gives the stationary distribution. M is
        non-singular exactly when P_π has a single recurrent class."""
        X = self.n_states
        M = torch.zeros(X + 1, X + 1, dtype=P_pi.dtype)
        M[:X, :X] = torch.eye(X, dtype=P_pi.dtype) - P_pi
        M[:X, X] = 1.0
        M[X, 0] = 1.0
        return M

    def solve_poisson(
        self, pi: torch.Tensor, reward: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        r"""Solve the average-reward Poisson equation for ``pi`` under a per-state reward.

        h + ρ·1 = reward + P_π h,  ⟨ν_π, h⟩ = 0 (report eq. 6), with ν_π the stationary
        distribution. Differentiable in ``pi`` and ``reward``.

        Returns:
            (nu [X], rho [], h [X]).

        Raises:
            ValueError: if ``pi`` does not induce a unique stationary distribution.
        """
        X = self.n_states
        M = self._poisson_matrix(self.transition_matrix(pi))
        rhs = torch.cat([reward, reward.new_zeros(1)])
        unit = torch.zeros(X + 1, dtype=M.dtype)
        unit[X] = 1.0
        try:
            sol = torch.linalg.solve(M, rhs)
            nu = torch.linalg.solve(M.T, unit)[:X]
        except RuntimeError as err:  # torch.linalg.LinAlgError subclasses RuntimeError
            raise ValueError(_NOT_UNICHAIN) from err
        h, rho = sol[:X], sol[X]
        resid = (nu @ (torch.eye(X, dtype=M.dtype) - M[:X, :X]) - nu).abs().max()
        if (
            not torch.isfinite(sol).all()
            or not torch.isfinite(nu).all()
            or nu.min() < -1e-9
            or resid > 1e-8
        ):
            raise ValueError(_NOT_UNICHAIN)
        h = h - nu @ h
        return nu, rho, h

    def stationary_distribution(self, pi: torch.Tensor) -> torch.Tensor:
        """ν_π: the unique ν with ν P_π = ν, Σ ν = 1, shape [X]."""
        pi = self.check_policy(pi)
        return self.solve_poisson(pi, (pi * self.r).sum(-1))[0]

    def evaluate(self, pi: torch.Tensor) -> PolicyEvaluation:
        r"""Exact average-reward evaluation of a stationary policy (report eqs. 1–8).

        Differentiable in ``pi`` (used for Lemma 2).

        Args:
            pi: policy, shape [X, A], rows summing to 1.

        Returns:
            :class:`PolicyEvaluation` with ρ, μ, ν, bias, Q and advantage.
        """
        pi = self.check_policy(pi)
        nu, rho, h = self.solve_poisson(pi, (pi * self.r).sum(-1))
        q = self.r - rho + self.next_value(h)
        return PolicyEvaluation(
            rho=rho,
            mu=nu[:, None] * pi,
            nu=nu,
            bias=h,
            q=q,
            advantage=q - h[:, None],
        )

    def average_reward(self, pi: torch.Tensor) -> torch.Tensor:
        """ρ(π) (report eq. 2). Differentiable in ``pi``."""
        return self.evaluate(pi).rho

    # ------------------------------------------------------------------ optimum
    def solve(self) -> LPSolution:
        r"""Solve max_{μ∈Δ} ⟨μ, r⟩ (report eq. 4) and its dual with scipy's HiGHS.

        Primal: max ⟨μ, r⟩ s.t. Σ_b μ(y, b) = Σ_{x,a} P(y|x, a) μ(x, a), Σ μ = 1, μ ≥ 0.
        Dual (Puterman §8.8): min ρ s.t. ρ + V(x) ≥ r(x, a) + Σ_y P(y|x, a) V(y).

        The returned ``rho`` is the exact evaluation of the extracted deterministic
        policy, so it is accurate to machine precision.
        """
        from scipy import sparse
        from scipy.optimize import linprog

        X, A = self.n_states, self.n_actions
        P = self.P.numpy().reshape(X * A, X)
        r = self.r.numpy().reshape(X * A)
        E = sparse.csr_array(np.repeat(np.eye(X), A, axis=0))  # E[(x,a), y] = 1[x == y]
        B = (E - sparse.csr_array(P)).tocsr()  # δ_V = r + P V − V = r − B V
        A_eq = sparse.vstack([B.T, np.ones((1, X * A))]).tocsr()
        b_eq = np.concatenate([np.zeros(X), [1.0]])
        opts = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}
        primal = linprog(
            -r, A_eq=A_eq, b_eq=b_eq, bounds=(0, None), method="highs-ds", options=opts
        )
        if primal.status != 0:
            raise RuntimeError(f"HiGHS failed on the primal LP: {primal.message}")
        # dual variables z = (ρ, V): minimise ρ s.t. -(ρ + (E - P) V) ≤ -r
        c = np.concatenate([[1.0], np.zeros(X)])
        A_ub = -sparse.hstack([np.ones((X * A, 1)), B]).tocsr()
        dual = linprog(
            c, A_ub=A_ub, b_ub=-r, bounds=[(None, None)] * (X + 1), method="highs-ds", options=opts
        )
        if dual.status != 0:
            raise RuntimeError(f"HiGHS failed on the dual LP: {dual.message}")
        mu = torch.as_tensor(np.clip(primal.x, 0.0, None).reshape(X, A), dtype=_DTYPE)
        V = torch.as_tensor(dual.x[1:], dtype=_DTYPE)
        # Deterministic optimal policy: the LP's action where the state is visited, the
        # action that attains the dual (Bellman) maximum elsewhere.
        greedy = (self.r + self.next_value(V)).argmax(-1)
        visited = mu.sum(-1) > 1e-12
        action = torch.where(visited, mu.argmax(-1), greedy)
        pi = torch.nn.functional.one_hot(action, A).to(_DTYPE)
        try:
            ev = self.evaluate(pi)
        except ValueError as err:
            raise ValueError(
                "the LP's optimal policy has several recurrent classes, but the exact "
                "solvers assume every policy is unichain (mix in a uniform teleport, e.g. "
                "FiniteMDP.garnet(..., teleport=0.05))"
            ) from err
        return LPSolution(
            rho=ev.rho,
            mu=ev.mu,
            pi=pi,
            bias=V - ev.nu @ V,
            primal_value=float(-primal.fun),
            dual_value=float(dual.fun),
        )

    def __repr__(self) -> str:
        return f"FiniteMDP(n_states={self.n_states}, n_actions={self.n_actions})"
