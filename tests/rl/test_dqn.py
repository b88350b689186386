"""Double DQN: its targets on a crafted batch differ from vanilla DQN's exactly as prescribed,
and the SB3 subclass trains with them."""

from __future__ import annotations

import gymnasium as gym
import pytest
import torch

from heatfleet.rl import dqn
from heatfleet.rl.dqn import DoubleDQN, double_dqn_targets, dqn_targets


def test_double_dqn_target_on_a_crafted_batch() -> None:
    online_next = torch.tensor([[1.0, 5.0, 0.0], [3.0, 0.0, 1.0], [0.0, 0.0, 9.0]])
    target_next = torch.tensor([[10.0, 2.0, 0.0], [4.0, 7.0, 1.0], [1.0, 1.0, 3.0]])
    rewards = torch.tensor([[1.0], [0.5], [-1.0]])
    dones = torch.tensor([[0.0], [0.0], [1.0]])
    double = double_dqn_targets(online_next, target_next, rewards, dones, 0.9)
    vanilla = dqn_targets(target_next, rewards, dones, 0.9)
    # row 0: online picks a=1, scored 2 by the target net (vanilla takes the target's max, 10)
    # row 1: online picks a=0, scored 4 (vanilla 7); row 2: terminal, both just the reward
    assert double[:, 0].tolist() == pytest.approx([1 + 0.9 * 2, 0.5 + 0.9 * 4, -1.0])
    assert vanilla[:, 0].tolist() == pytest.approx([1 + 0.9 * 10, 0.5 + 0.9 * 7, -1.0])
    # when both networks agree on the argmax, the two targets coincide
    assert torch.equal(
        double_dqn_targets(target_next, target_next, rewards, dones, 0.9),
        dqn_targets(target_next, rewards, dones, 0.9),
    )


def test_double_dqn_trains_with_its_targets(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = []
    original = dqn.double_dqn_targets

    def spy(*args: torch.Tensor) -> torch.Tensor:
        calls.append(args[0].shape)
        return original(*args)

    monkeypatch.setattr(dqn, "double_dqn_targets", spy)
    env = gym.make("CartPole-v1")
    model = DoubleDQN("MlpPolicy", env, learning_starts=50, train_freq=4, batch_size=16, seed=0)
    before = [p.detach().clone() for p in model.q_net.parameters()]
    model.learn(200)
    assert calls and calls[0] == (16, 2)  # [batch, actions] of the online network on s'
    assert model._n_updates == len(calls)  # every gradient step used Double DQN's targets
    after = list(model.q_net.parameters())
    assert any(not torch.equal(a, b) for a, b in zip(before, after, strict=True))
