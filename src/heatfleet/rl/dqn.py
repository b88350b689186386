"""Double DQN (van Hasselt et al., 2016) on stable-baselines3, whose ``DQN`` is vanilla.

Vanilla DQN bootstraps from ``max_a Q_target(s', a)``, which overestimates values because the
same network both picks and scores the action. Double DQN picks the action with the online
network and scores it with the target network:
``y = r + γ (1 - done) Q_target(s', argmax_a Q_online(s', a))``.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from stable_baselines3 import DQN
from stable_baselines3.common.type_aliases import DictReplayBufferSamples, ReplayBufferSamples
from torch import Tensor

from heatfleet.rl.replay import DictPrioritizedReplayBuffer


def dqn_targets(
    target_next: Tensor, rewards: Tensor, dones: Tensor, discounts: Tensor | float
) -> Tensor:
    """Vanilla DQN's TD targets ``[B, 1]`` from the target network's ``Q(s', ·)`` ``[B, A]``."""
    value = target_next.max(dim=1, keepdim=True).values
    return rewards + (1 - dones) * discounts * value


def double_dqn_targets(
    online_next: Tensor,
    target_next: Tensor,
    rewards: Tensor,
    dones: Tensor,
    discounts: Tensor | float,
) -> Tensor:
    """Double DQN's TD targets ``[B, 1]``: the online network's ``Q(s', ·)`` ``[B, A]`` picks
    the action, the target network's ``[B, A]`` scores it; rewards and dones ``[B, 1]``."""
    best = online_next.argmax(dim=1, keepdim=True)
    return rewards + (1 - dones) * discounts * target_next.gather(1, best)


class DoubleDQN(DQN):
    """SB3's ``DQN`` with Double DQN targets; everything else (replay, exploration, target
    updates, Huber loss, gradient clipping, n-step discounts) as SB3 configures it. With a
    :class:`heatfleet.rl.replay.DictPrioritizedReplayBuffer` the loss is importance-weighted,
    ``β`` annealed linearly from the buffer's to 1 over training, and the batch's TD errors
    become its priorities."""

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        """``gradient_steps`` updates on replay batches of ``batch_size``."""
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        losses = []
        assert self.replay_buffer is not None  # made when the model is set up
        if isinstance(self.replay_buffer, DictPrioritizedReplayBuffer):
            self.replay_buffer.anneal(1.0 - self._current_progress_remaining)
        for _ in range(gradient_steps):
            batch = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)
            loss = self._loss(batch)
            losses.append(loss.item())
            self.policy.optimizer.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
            self.policy.optimizer.step()
        self._n_updates += gradient_steps
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/loss", float(np.mean(losses)))

    def _loss(self, batch: ReplayBufferSamples | DictReplayBufferSamples) -> Tensor:
        """The Huber loss of one batch against its Double DQN targets (importance-weighted,
        and the priorities updated, under prioritised replay)."""
        discounts = batch.discounts if batch.discounts is not None else self.gamma
        with torch.no_grad():
            target = double_dqn_targets(
                self.q_net(batch.next_observations),
                self.q_net_target(batch.next_observations),
                batch.rewards,
                batch.dones,
                discounts,
            )
        current = self.q_net(batch.observations).gather(1, batch.actions.long())
        buffer = self.replay_buffer
        if not isinstance(buffer, DictPrioritizedReplayBuffer):
            return F.smooth_l1_loss(current, target)
        weights = torch.as_tensor(buffer.weights, device=current.device).reshape(-1, 1)
        buffer.update_priorities((current - target).detach().cpu().numpy().ravel())
        return (weights * F.smooth_l1_loss(current, target, reduction="none")).mean()
