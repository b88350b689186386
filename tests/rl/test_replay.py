"""n-step returns over dictionary observations: reference values, a step-by-step walk of the
circular buffer (episode ends, truncations, the newest transition, wrap-around), one step equal
to SB3's own buffer, and a Double DQN that trains with them; prioritised replay: the sum tree
against a cumulative sum, sampling frequencies and importance weights against the priorities."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces
from stable_baselines3.common.buffers import DictReplayBuffer

from heatfleet.rl.dqn import DoubleDQN
from heatfleet.rl.replay import (
    DictNStepReplayBuffer,
    DictPrioritizedReplayBuffer,
    SumTree,
    nstep_returns,
)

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


def _dict_cartpole_model(buffer: type, kwargs: dict[str, float]) -> DoubleDQN:
    """A Double DQN on CartPole with its observation in a dictionary, replaying from
    ``buffer`` built with ``kwargs``."""
    env = gym.wrappers.TransformObservation(
        gym.make("CartPole-v1"),
        lambda o: {"x": o},
        spaces.Dict({"x": gym.make("CartPole-v1").observation_space}),
    )
    return DoubleDQN(
        "MultiInputPolicy",
        env,
        learning_starts=50,
        batch_size=16,
        seed=0,
        replay_buffer_class=buffer,
        replay_buffer_kwargs=kwargs,
    )


def test_double_dqn_trains_on_nstep_returns() -> None:
    model = _dict_cartpole_model(DictNStepReplayBuffer, {"n_steps": 3, "gamma": 0.99})
    before = [p.detach().clone() for p in model.q_net.parameters()]
    model.learn(200)
    assert isinstance(model.replay_buffer, DictNStepReplayBuffer)
    assert model._n_updates > 0
    after = list(model.q_net.parameters())
    assert any(not torch.equal(x, y) for x, y in zip(before, after, strict=True))


def test_sum_tree_finds_the_leaf_of_each_prefix() -> None:
    rng = np.random.default_rng(0)
    values = rng.random(37) * (rng.random(37) < 0.7)  # some leaves zero
    tree = SumTree(37)
    tree.set(np.arange(37), values)
    assert tree.total == pytest.approx(values.sum())
    prefix = rng.random(500) * values.sum()
    expected = np.searchsorted(np.cumsum(values), prefix, side="right")
    assert np.array_equal(tree.find(prefix), expected)
    assert (values[tree.find(prefix)] > 0).all()
    tree.set(np.array([3, 3, 5]), np.array([9.0, 2.0, 0.0]))  # a repeated leaf: its last value
    values[[3, 5]] = [2.0, 0.0]
    assert tree.total == pytest.approx(values.sum())
    assert tree.leaf(np.array([3, 5])).tolist() == [2.0, 0.0]


def _prioritized(filled: int, alpha: float = 1.0) -> DictPrioritizedReplayBuffer:
    buf = DictPrioritizedReplayBuffer(
        20, SPACE, spaces.Discrete(3), n_envs=2, n_steps=1, gamma=GAMMA, alpha=alpha, beta=0.5
    )
    _filled(buf, filled, seed=4)
    return buf


def test_prioritized_sampling_follows_the_priorities() -> None:
    buf = _prioritized(6)  # 12 transitions, each at the first largest priority (1)
    assert buf.tree.total == pytest.approx(12.0)
    np.random.seed(5)  # noqa: NPY002  # the generator SB3's buffers draw from
    buf.sample(12)
    assert sorted(buf.leaves.tolist()) == list(range(12))  # one per stratum: each once
    assert np.allclose(buf.weights, 1.0)
    priorities = np.arange(1, 13, dtype=np.float64)
    buf.update_priorities(priorities[buf.leaves] - 1e-6)
    assert buf.max_priority == pytest.approx(12.0)
    counts = np.zeros(12)
    for _ in range(400):
        batch = buf.sample(30)
        counts += np.bincount(buf.leaves, minlength=12)
        rows, envs = np.divmod(buf.leaves, 2)
        assert np.array_equal(batch.observations["x"][:, 0].numpy(), rows)  # stored (step, env)
        assert np.array_equal(batch.observations["x"][:, 1].numpy(), envs)
    share = counts / counts.sum()
    assert np.allclose(share, priorities / priorities.sum(), atol=0.004)
    # importance weights (N P)^-β over the batch's largest, by hand
    p = priorities[buf.leaves] / priorities.sum()
    w = (12 * p) ** -0.5
    assert np.allclose(buf.weights, w / w.max(), rtol=1e-5)


def test_new_transitions_take_the_largest_priority_and_beta_anneals() -> None:
    buf = _prioritized(3, alpha=0.5)
    buf.sample(4)
    buf.update_priorities(np.array([16.0, 0.0, 1.0, 4.0]))
    row = buf.pos
    _filled(buf, 1, seed=9)
    assert buf.tree.leaf(np.array([2 * row, 2 * row + 1])).tolist() == pytest.approx([4.0, 4.0])
    buf.anneal(0.5)
    assert buf.beta == pytest.approx(0.75)
    buf.anneal(2.0)
    assert buf.beta == 1.0


def test_double_dqn_trains_on_prioritized_replay() -> None:
    kwargs = {"n_steps": 3, "gamma": 0.99, "alpha": 0.6, "beta": 0.4}
    model = _dict_cartpole_model(DictPrioritizedReplayBuffer, kwargs)
    model.learn(300)
    buf = model.replay_buffer
    assert isinstance(buf, DictPrioritizedReplayBuffer)
    stored = buf.tree.leaf(np.arange(buf.pos))
    assert len(np.unique(stored)) > 10  # the TD errors replaced the first priorities
    assert 0.4 < buf.beta <= 1.0
