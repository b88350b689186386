"""n-step returns over dictionary observations: reference values, a step-by-step walk of the
circular buffer (episode ends, truncations, the newest transition, wrap-around), one step equal
to SB3's own buffer, and a Double DQN that trains with them."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces
from stable_baselines3.common.buffers import DictReplayBuffer

from heatfleet.rl.dqn import DoubleDQN
from heatfleet.rl.replay import DictNStepReplayBuffer, nstep_returns

GAMMA = 0.9
SPACE = spaces.Dict({"x": spaces.Box(-1e9, 1e9, (2,), np.float32)})


def test_nstep_returns_reference_values() -> None:
    rewards = np.array([[1.0, 2.0, 3.0], [1.0, 2.0, 3.0], [5.0, 1.0, 1.0]])
    ends = np.array([[False, False, False], [False, True, False], [True, True, False]])
    returns, steps = nstep_returns(rewards, ends, 0.5)
    assert returns.tolist() == pytest.approx([1 + 0.5 * 2 + 0.25 * 3, 1 + 0.5 * 2, 5.0])
    assert steps.tolist() == [3, 2, 1]


def _filled(buffer: DictReplayBuffer, steps: int, seed: int) -> None:
    """``steps`` transitions per environment: observation (step, env), random rewards, episode
    ends and truncations."""
    rng = np.random.default_rng(seed)
    n = buffer.n_envs
    for s in range(steps):
        obs = {"x": np.array([[s, e] for e in range(n)], np.float32)}
        nxt = {"x": np.array([[s + 0.5, e] for e in range(n)], np.float32)}
        done = rng.random(n) < 0.25
        truncated = done & (rng.random(n) < 0.5)
        infos = [{"TimeLimit.truncated": bool(t)} for t in truncated]
        buffer.add(obs, nxt, rng.integers(0, 3, (n, 1)), rng.normal(size=n), done, infos)


def _walk(buf: DictReplayBuffer, i: int, e: int, n: int) -> tuple[float, float, float, float]:
    """Reference: return, next observation's step, done and discount of index ``i``, env ``e``,
    walking the buffer one step at a time."""
    newest = (buf.pos - 1) % buf.buffer_size
    total = 0.0
    for k in range(n):
        idx = (i + k) % buf.buffer_size
        total += GAMMA**k * float(buf.rewards[idx, e])
        if buf.dones[idx, e] or idx == newest or k == n - 1:
            done = float(buf.dones[idx, e] and not buf.timeouts[idx, e])
            return total, float(buf.next_observations["x"][idx, e, 0]), done, GAMMA ** (k + 1)
    raise AssertionError("unreachable")


@pytest.mark.parametrize("filled", [7, 23])  # partly filled; wrapped around twice
def test_samples_match_a_step_by_step_walk(filled: int) -> None:
    buf = DictNStepReplayBuffer(  # SB3 splits the size among the environments: 10 rows
        20, SPACE, spaces.Discrete(3), n_envs=2, n_steps=4, gamma=GAMMA
    )
    _filled(buf, filled, seed=filled)
    inds = np.arange(min(filled, 10))
    np.random.seed(0)  # noqa: NPY002  # the generator SB3's buffers draw from
    batch = buf._get_samples(inds)
    assert batch.discounts is not None
    obs = batch.observations["x"].numpy()
    for row, i in enumerate(inds):
        e = int(obs[row, 1])
        assert obs[row, 0] == buf.observations["x"][i, e, 0]
        ret, nxt, done, discount = _walk(buf, int(i), e, 4)
        assert float(batch.rewards[row, 0]) == pytest.approx(ret, rel=1e-6)
        assert float(batch.next_observations["x"][row, 0]) == nxt
        assert float(batch.dones[row, 0]) == done
        assert float(batch.discounts[row, 0]) == pytest.approx(discount, rel=1e-6)
    # some sequences were cut by an end, some ran all four steps
    full = np.isclose(batch.discounts[:, 0].numpy(), GAMMA**4)
    assert full.any() and not full.all()


def test_one_step_samples_what_sb3_samples() -> None:
    ours = DictNStepReplayBuffer(20, SPACE, spaces.Discrete(3), n_envs=2, n_steps=1, gamma=GAMMA)
    sb3 = DictReplayBuffer(20, SPACE, spaces.Discrete(3), n_envs=2)
    _filled(ours, 13, seed=1)
    _filled(sb3, 13, seed=1)
    inds = np.arange(10)
    np.random.seed(3)  # noqa: NPY002  # the generator SB3's buffers draw from
    a = ours._get_samples(inds)
    np.random.seed(3)  # noqa: NPY002  # the generator SB3's buffers draw from
    b = sb3._get_samples(inds)
    assert a.discounts is not None
    for field in ("actions", "dones", "rewards"):
        assert torch.equal(getattr(a, field), getattr(b, field)), field
    assert torch.equal(a.observations["x"], b.observations["x"])
    assert torch.equal(a.next_observations["x"], b.next_observations["x"])
    assert torch.allclose(a.discounts, torch.full((10, 1), GAMMA))


def test_double_dqn_trains_on_nstep_returns() -> None:
    env = gym.wrappers.TransformObservation(
        gym.make("CartPole-v1"),
        lambda o: {"x": o},
        spaces.Dict({"x": gym.make("CartPole-v1").observation_space}),
    )
    model = DoubleDQN(
        "MultiInputPolicy",
        env,
        learning_starts=50,
        batch_size=16,
        seed=0,
        replay_buffer_class=DictNStepReplayBuffer,
        replay_buffer_kwargs={"n_steps": 3, "gamma": 0.99},
    )
    before = [p.detach().clone() for p in model.q_net.parameters()]
    model.learn(200)
    assert isinstance(model.replay_buffer, DictNStepReplayBuffer)
    assert model._n_updates > 0
    after = list(model.q_net.parameters())
    assert any(not torch.equal(x, y) for x, y in zip(before, after, strict=True))
