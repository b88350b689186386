"""Training's MLflow outputs: SB3's records forwarded as metrics (without changing what is
learnt) and the saved policy logged as an MLflow model that acts as the policy."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import mlflow
import numpy as np
import pytest
import torch
from stable_baselines3.common.logger import Logger

from heatfleet.config import compose, validate
from heatfleet.rl.agent import load_policy, q_net_state, save_policy
from heatfleet.rl.env import observation_space
from heatfleet.rl.scenario import empty_run
from heatfleet.rl.train import MetricsWriter, RunPool, log_policy_model, train_agent
from heatfleet.tracking import model_run, stage_run, tracking_uri
from tests.rl.conftest import env_config, open_layout, still_run


@pytest.fixture
def model_run_id(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> str:
    """A finished model run under a stage run in a sqlite store under ``tmp_path``."""
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    with stage_run("rl", {}, "tiny", 0, None, "rl-test", tmp_path):
        with model_run("double_dqn", {}) as run:
            pass
    return str(run.run_id)


def test_metrics_writer_forwards_the_numbers_of_a_dump(model_run_id: str, tmp_path: Path) -> None:
    client = mlflow.MlflowClient(tracking_uri(None, tmp_path))
    logged: list[tuple[dict[str, float], int]] = []

    def sink(metrics: dict[str, float], step: int) -> None:
        logged.append((metrics, step))
        client.log_batch(
            model_run_id,
            metrics=[mlflow.entities.Metric(k, v, 0, step) for k, v in metrics.items()],
        )

    sb3 = Logger(folder=None, output_formats=[MetricsWriter(sink)])
    sb3.record("train/loss", 0.25)
    sb3.record("rollout/ep_rew_mean", np.float32(-3.5))
    sb3.record("train/n_updates", 7)
    sb3.record("time/note", "text")
    sb3.record("train/hidden", 1.0, exclude="mlflow")
    sb3.record("train/nan", float("nan"))
    sb3.dump(step=120)
    sb3.dump(step=130)  # nothing recorded since: nothing forwarded
    assert logged == [
        ({"train/loss": 0.25, "rollout/ep_rew_mean": -3.5, "train/n_updates": 7.0}, 120)
    ]
    loss = client.get_metric_history(model_run_id, "train/loss")
    assert [(m.value, m.step) for m in loss] == [(0.25, 120)]
    assert set(client.get_run(model_run_id).data.metrics) == {
        "train/loss", "rollout/ep_rew_mean", "train/n_updates"
    }  # fmt: skip


def _toy() -> tuple[dict[str, Any], RunPool, dict[str, list[tuple[str, str]]], Any]:
    layout = open_layout(20, 20)
    runs = [empty_run(layout, 200), still_run(layout, 200, [(5, 5)])]
    r = validate(compose()).rl
    train = dict(timesteps=600, learning_starts=50, buffer_size=500, batch_size=8, n_envs=1)
    stages = dict(workers=[0, 1], eval_every=300, eval_episodes=2, max_stage_steps=300)
    r = r.model_copy(
        update={
            "env": env_config(window_cells=7),
            "train": r.train.model_copy(update={**train, "threads": 1}),
            "curriculum": r.curriculum.model_copy(update=stages),
        }
    )
    return {"toy": layout}, RunPool(runs, None), {"toy": [("W", "E")]}, r


def test_sb3_records_reach_the_sink_and_leave_the_training_as_it_was() -> None:
    layouts, pool, pairs, r = _toy()
    logged: list[tuple[dict[str, float], int]] = []
    plain, _ = train_agent(layouts, pool, pool, pairs, r, 3)
    tracked, _ = train_agent(layouts, pool, pool, pairs, r, 3, lambda m, s: logged.append((m, s)))
    a, b = q_net_state(plain), q_net_state(tracked)
    assert all(torch.equal(a[k], b[k]) for k in a)
    sb3 = [(m, s) for m, s in logged if "rollout/exploration_rate" in m]
    assert sb3 and all(0 < s <= 600 for _, s in sb3)
    assert any("train/loss" in m for m, _ in sb3)


def test_logged_policy_acts_as_the_policy(model_run_id: str, tmp_path: Path) -> None:
    layouts, pool, pairs, r = _toy()
    r = r.model_copy(update={"train": r.train.model_copy(update={"timesteps": 300})})
    model, _ = train_agent(layouts, pool, pool, pairs, r, 1)
    path = tmp_path / "rl" / "policy.pt"
    path.parent.mkdir()
    save_policy(path, model, {"env": r.env.model_dump(), "train": r.train.model_dump()})
    uri = log_policy_model(model_run_id, path, r.env)

    loaded = mlflow.pyfunc.load_model(uri)
    space = observation_space(r.env)
    space.seed(4)
    samples = [space.sample() for _ in range(16)]
    batch = {k: np.stack([s[k] for s in samples]).astype(np.float32) for k in space}
    got = loaded.predict(batch)
    policy, _ = load_policy(path)
    assert got.dtype == np.int64 and got.shape == (16,)
    np.testing.assert_array_equal(got, policy.predict(batch, deterministic=True)[0])
    np.testing.assert_array_equal(got, model.predict(batch, deterministic=True)[0])
    names = [spec.name for spec in loaded.metadata.get_input_schema().inputs]
    assert names == list(space)
