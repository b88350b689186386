"""n-step returns for dictionary observations (SB3's ``NStepReplayBuffer`` takes flat
observations only; the follower's are ``map`` and ``scalars``).

A transition sampled at buffer index ``i`` of one environment's column is followed forward for
up to ``n`` steps; the sequence ends early at an episode's end (terminated or truncated) or at
the newest transition written (what follows it in the circular buffer is an older episode, or
nothing). The sample's reward is the discounted sum ``Σ_{k<m} γ^k r_{i+k}`` over the ``m``
steps kept, its next observation and done flag are those of step ``i + m - 1`` (done only when
that step terminated: a truncation bootstraps), and its discount is ``γ^m``, which
:class:`heatfleet.rl.dqn.DoubleDQN` applies in place of ``γ``. Nothing extra is stored:
returns are computed when a batch is sampled, from the rewards the buffer holds.

:class:`DictPrioritizedReplayBuffer` draws the same samples by priority instead of uniformly.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from stable_baselines3.common.buffers import DictReplayBuffer
from stable_baselines3.common.type_aliases import DictReplayBufferSamples
from stable_baselines3.common.vec_env import VecNormalize


def nstep_returns(
    rewards: NDArray[np.floating], ends: NDArray[np.bool_], gamma: float
) -> tuple[NDArray[np.float32], NDArray[np.int64]]:
    """Discounted returns over sequences cut after their first end.

    Args:
        rewards: ``[B, n]`` the rewards of ``n`` consecutive steps from each sampled one.
        ends: ``[B, n]`` whether the sequence stops after that step.
        gamma: the discount per step.

    Returns:
        ``returns [B]`` (``Σ_{k<m} γ^k r_k``) and ``steps [B]``, the steps ``m`` kept (one past
        the first end, ``n`` when none).
    """
    n = rewards.shape[1]
    steps = np.where(ends.any(axis=1), ends.argmax(axis=1) + 1, n).astype(np.int64)
    kept = np.arange(n)[None, :] < steps[:, None]
    discount = gamma ** np.arange(n, dtype=np.float64)
    returns = (rewards * discount * kept).sum(axis=1)
    return returns.astype(np.float32), steps


class DictNStepReplayBuffer(DictReplayBuffer):
    """SB3's dictionary replay buffer sampling ``n_steps``-step returns (module docstring);
    ``n_steps = 1`` samples what :class:`DictReplayBuffer` does, with the discount ``γ``."""

    def __init__(self, *args: Any, n_steps: int = 3, gamma: float = 0.99, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        if n_steps < 1:
            raise ValueError(f"n_steps must be >= 1, got {n_steps}")
        self.n_steps, self.gamma = n_steps, gamma

    def _get_samples(  # type: ignore[override]  # SB3 types the flat buffer's samples
        self, batch_inds: NDArray[np.int64], env: VecNormalize | None = None
    ) -> DictReplayBufferSamples:
        """The batch at ``batch_inds`` (each from a random environment's column)."""
        # the global generator, as SB3's buffers draw it: SB3's seed makes the draws repeat
        envs = np.random.randint(0, high=self.n_envs, size=(len(batch_inds),))  # noqa: NPY002
        return self._samples(batch_inds, envs, env)

    def _samples(
        self, batch_inds: NDArray[np.int64], envs: NDArray[np.int64], env: VecNormalize | None
    ) -> DictReplayBufferSamples:
        """The batch of rows ``batch_inds`` and environment columns ``envs`` (both ``[B]``)."""
        seq = (batch_inds[:, None] + np.arange(self.n_steps)[None, :]) % self.buffer_size
        cols = envs[:, None]
        ends = self.dones[seq, cols].astype(bool) | (seq == (self.pos - 1) % self.buffer_size)
        rewards = self._normalize_reward(self.rewards[seq, cols], env)
        returns, steps = nstep_returns(rewards, ends, self.gamma)
        last = seq[np.arange(len(batch_inds)), steps - 1]
        terminal = self.dones[last, envs] * (1 - self.timeouts[last, envs])
        obs = self._normalize_obs(
            {k: o[batch_inds, envs] for k, o in self.observations.items()}, env
        )
        nxt = self._normalize_obs(
            {k: o[last, envs] for k, o in self.next_observations.items()}, env
        )
        assert isinstance(obs, dict) and isinstance(nxt, dict)  # dict observations in, dict out
        return DictReplayBufferSamples(
            observations={k: self.to_torch(v) for k, v in obs.items()},
            actions=self.to_torch(self.actions[batch_inds, envs]),
            next_observations={k: self.to_torch(v) for k, v in nxt.items()},
            dones=self.to_torch(terminal.reshape(-1, 1)),
            rewards=self.to_torch(returns.reshape(-1, 1)),
            discounts=self.to_torch((self.gamma ** steps.astype(np.float32)).reshape(-1, 1)),
        )


class SumTree:
    """Non-negative priorities of ``capacity`` leaves with their sums in a binary tree: set
    and prefix-sum search in ``O(log capacity)`` per leaf, vectorised over batches."""

    def __init__(self, capacity: int) -> None:
        self.size = 1 << max(1, (capacity - 1).bit_length())
        self.tree = np.zeros(2 * self.size)

    @property
    def total(self) -> float:
        """The sum of every leaf."""
        return float(self.tree[1])

    def leaf(self, leaves: NDArray[np.int64]) -> NDArray[np.float64]:
        """The values of ``leaves`` ``[B]``."""
        out: NDArray[np.float64] = self.tree[leaves + self.size]
        return out

    def set(self, leaves: NDArray[np.int64], values: NDArray[np.float64]) -> None:
        """Set ``leaves`` ``[B]`` to ``values`` ``[B]`` (a repeated leaf: its last value)."""
        node = leaves + self.size
        self.tree[node] = values
        while node[0] > 1:  # every leaf lies at the same depth
            node = np.unique(node // 2)
            self.tree[node] = self.tree[2 * node] + self.tree[2 * node + 1]

    def find(self, prefix: NDArray[np.float64]) -> NDArray[np.int64]:
        """The leaf ``[B]`` whose span of the cumulative sum holds each of ``prefix`` ``[B]``
        (in ``[0, total)``); never a leaf of zero value."""
        node = np.ones(len(prefix), dtype=np.int64)
        rest = np.asarray(prefix, dtype=np.float64).copy()
        while node[0] < self.size:
            left = 2 * node
            right = (rest >= self.tree[left]) & (self.tree[left + 1] > 0)
            rest = np.where(right, rest - self.tree[left], rest)
            node = np.where(right, left + 1, left)
        return node - self.size


class DictPrioritizedReplayBuffer(DictNStepReplayBuffer):
    """Proportional prioritised replay (Schaul et al., 2016) over the n-step buffer: a
    transition is sampled with probability ``p^α / Σ p^α``, ``p`` its last absolute TD error
    (new ones: the largest seen so far), in ``B`` strata of the cumulative sum; the learner
    weights its loss by ``(N P)^-β`` over the batch's largest (:attr:`weights`; ``β`` from
    ``beta`` at the start to 1 at the end, :meth:`anneal`) and reports the TD errors back
    (:meth:`update_priorities`)."""

    def __init__(self, *args: Any, alpha: float = 0.6, beta: float = 0.4, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.alpha, self.beta_start, self.beta = alpha, beta, beta
        self.tree = SumTree(self.buffer_size * self.n_envs)
        self.max_priority = 1.0
        self.leaves = np.zeros(0, dtype=np.int64)
        self.weights = np.zeros(0, dtype=np.float32)

    def add(self, *args: Any, **kwargs: Any) -> None:
        """Store one transition per environment at the largest priority so far."""
        row = self.pos
        super().add(*args, **kwargs)
        leaves = row * self.n_envs + np.arange(self.n_envs)
        self.tree.set(leaves, np.full(self.n_envs, self.max_priority**self.alpha))

    def sample(  # type: ignore[override]  # SB3 types the flat buffer's samples
        self, batch_size: int, env: VecNormalize | None = None
    ) -> DictReplayBufferSamples:
        """A batch drawn by priority; its leaves and importance weights ``[B]`` are kept."""
        total = self.tree.total
        draws = np.random.random(batch_size)  # noqa: NPY002  # SB3 seeds the global generator
        self.leaves = self.tree.find((np.arange(batch_size) + draws) * (total / batch_size))
        stored = (self.buffer_size if self.full else self.pos) * self.n_envs
        w = (stored * self.tree.leaf(self.leaves) / total) ** -self.beta
        self.weights = (w / w.max()).astype(np.float32)
        rows, envs = np.divmod(self.leaves, self.n_envs)
        return self._samples(rows, envs, env)

    def anneal(self, progress: float) -> None:
        """Set ``β`` for the training's ``progress`` (0 at the start, 1 at the end)."""
        self.beta = self.beta_start + (1.0 - self.beta_start) * min(max(progress, 0.0), 1.0)

    def update_priorities(self, td_errors: NDArray[np.floating]) -> None:
        """The last batch's absolute TD errors ``[B]`` as its new priorities."""
        p = np.abs(td_errors).astype(np.float64) + 1e-6
        self.max_priority = max(self.max_priority, float(p.max()))
        self.tree.set(self.leaves, p**self.alpha)
