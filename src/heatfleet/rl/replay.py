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
