"""The RL agent as a live follower: on live frames it sees and chooses exactly what it would in
its environment replaying the same frames, and the service drives its robots by it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

from heatfleet.config import RLEnvConfig, compose, validate
from heatfleet.errors import InputError
from heatfleet.fleet.tasks import Task
from heatfleet.rl.agent import load_policy, save_policy
from heatfleet.rl.env import PathFollowEnv
from heatfleet.rl.evaluate import model_policy
from heatfleet.rl.motion import Stride, move
from heatfleet.rl.scenario import PlanningLayout, RunFrames, empty_run
from heatfleet.rl.train import build_model
from heatfleet.serve.agent import LiveAgent
from heatfleet.serve.service import LiveService
from heatfleet.serve.site import load_site
from tests.rl.conftest import env_config, open_layout
from tests.serve.conftest import site_config, write_site
from tests.serve.test_loop import feed


def write_policy(root: Path, layout: PlanningLayout, env_cfg: RLEnvConfig) -> Path:
    """An untrained policy for ``env_cfg`` at ``root/models/rl/policy.pt``."""
    env = PathFollowEnv(
        {layout.key: layout}, [empty_run(layout, 200)], {layout.key: [("W", "E")]}, env_cfg
    )
    train = validate(compose()).rl.train.model_copy(update={"buffer_size": 100, "threads": 1})
    model = build_model(DummyVecEnv([lambda: env]), train, 0)
    path = root / "models/rl/policy.pt"
    path.parent.mkdir(parents=True, exist_ok=True)
    save_policy(path, model, {"env": env_cfg.model_dump(), "train": train.model_dump()})
    return path


def walkers(layout: PlanningLayout, seconds: int) -> np.ndarray:
    """``[T, ny, nx]`` uint8 counts of a few workers scattered over the free cells."""
    rng = np.random.default_rng(3)
    frames = (rng.random((seconds, *layout.grid.shape)) < 0.08).astype(np.uint8)
    frames[:, layout.blocked] = 0
    return frames


def test_the_live_agent_sees_and_acts_as_in_its_environment(tmp_path: Path) -> None:
    write_site(tmp_path, forecaster=False)
    lay = load_site(site_config(forecaster=False), tmp_path).layout
    env_cfg = env_config(window_cells=7, history_s=2, forecast="none")
    path = write_policy(tmp_path, lay, env_cfg)
    act = model_policy(load_policy(path)[0])
    frames = walkers(lay, 80)
    env = PathFollowEnv(
        {lay.key: lay}, [RunFrames("toy/walkers", lay.key, 3, 0, frames)],
        {lay.key: [("W", "E")]}, env_cfg,
    )  # fmt: skip
    goal, t0 = lay.access["E"], 5
    env.start_leg(0, t0, lay.access["W"], goal)
    agent = LiveAgent(lay, path, None, env_cfg)
    for t in range(t0 - 2, t0):
        agent.observe(frames[t], None)
    headings = []
    for t in range(t0, t0 + 40):
        agent.observe(frames[t], None)
        want = env.observation()
        heading = agent.heading("amr1", t, (env.x, env.y), goal)
        got = agent.legs["amr1"].env.observation()
        assert np.array_equal(got["map"], want["map"]), t
        assert np.array_equal(got["scalars"], want["scalars"]), t
        assert heading == act(env, want)
        headings.append(heading)
        bumped = False  # as the fleet reports: a stop bumps nothing
        if heading is not None:
            stride = Stride(env_cfg.speed_mps, env_cfg.substep_m, goal, env_cfg.goal_radius_m)
            bumped = move(lay.grid, lay.blocked, env.x, env.y, heading, stride).bumped
        agent.moved("amr1", bumped)
        if any(env.drive(heading)[2:4]):
            break
    assert len(set(headings)) > 1  # the frames changed what it saw and chose


def test_the_live_agent_stops_a_robot_it_cannot_bring_to_its_goal(tmp_path: Path) -> None:
    pocket = [(i, j) for i in (4, 5, 6) for j in (4, 5, 6) if (i, j) != (5, 5)]
    lay = open_layout(30, 20, walls=pocket)
    env_cfg = env_config(window_cells=7, history_s=0, forecast="none")
    agent = LiveAgent(lay, write_policy(tmp_path, lay, env_cfg), None, env_cfg)
    agent.observe(np.zeros(lay.grid.shape, np.uint8), None)
    assert agent.heading("amr1", 0, (5.5, 5.5), lay.access["E"]) is None and not agent.legs
    assert agent.heading("amr2", 0, lay.access["W"], lay.access["E"]) is not None or agent.legs
    slow = env_cfg.model_copy(update={"speed_mps": 0.5})
    with pytest.raises(InputError, match=r"policy\.pt: trained with rl\.env\.speed_mps = 1\.0"):
        LiveAgent(lay, tmp_path / "models/rl/policy.pt", None, slow)


def test_the_service_drives_its_robots_by_the_agent(tmp_path: Path) -> None:
    write_site(tmp_path, forecaster=False)
    lay = load_site(site_config(forecaster=False), tmp_path).layout
    write_policy(tmp_path, lay, env_config(window_cells=7, history_s=2, forecast="none"))
    svc = LiveService(site_config("serve.follower=agent", forecaster=False), tmp_path)
    act = model_policy(load_policy(tmp_path / "models/rl/policy.pt")[0])
    agent = svc.fleet.agent
    assert agent is not None
    svc.fleet.add_tasks([Task("T1", 0.0, "W", "E", 0, 600.0)])
    driven: list[float | None] = []
    for t in range(8):
        feed(svc, t, [(15.5, 15.5)])
        busy = next(c for c in svc.fleet.commands.values() if c.task_id == "T1")
        assert busy.goal == lay.access["W"] and busy.leg == "to_origin"
        if t < 2:  # two seconds of history before the agent drives
            assert busy.heading_deg is None and not agent.legs
        else:
            assert list(agent.legs) == [busy.robot_id]
            env = agent.legs[busy.robot_id].env
            chosen = act(env, env.observation())  # the policy's heading from what it saw
            assert busy.heading_deg == (None if chosen is None else pytest.approx(10.0 * chosen))
            driven.append(busy.heading_deg)
    assert any(d is not None for d in driven), driven  # it drove, not only stopped
    write_policy(tmp_path, lay, env_config(window_cells=7, forecast="oracle", horizons=[2, 5]))
    with pytest.raises(InputError, match=r"policy\.pt.*forecast layers at \[2, 5\]"):
        LiveService(site_config("serve.follower=agent", forecaster=False), tmp_path)
