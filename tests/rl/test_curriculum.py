"""The curriculum callback promotes on the validation success rate, or on its step budget,
and keeps the best weights of the last stage; the features extractor's shapes."""

from __future__ import annotations

import torch
from stable_baselines3.common.vec_env import DummyVecEnv

from heatfleet.config import compose, validate
from heatfleet.rl.curriculum import CurriculumCallback
from heatfleet.rl.env import PathFollowEnv
from heatfleet.rl.evaluate import EpisodeResult
from heatfleet.rl.features import MapExtractor
from heatfleet.rl.scenario import empty_run
from heatfleet.rl.train import build_model
from tests.rl.conftest import env_config, open_layout, still_run


def _model():  # type: ignore[no-untyped-def]
    layout = open_layout(20, 20)
    runs = [
        empty_run(layout, 200),
        still_run(layout, 200, [(5, 5)]),
        still_run(layout, 200, [(5, 5), (6, 6)]),
    ]
    cfg = env_config(window_cells=7)
    venv = DummyVecEnv([lambda: PathFollowEnv({"toy": layout}, runs, {"toy": [("W", "E")]}, cfg)])
    t = validate(compose()).rl.train.model_copy(
        update={"learning_starts": 50, "buffer_size": 500, "batch_size": 8, "n_envs": 1}
    )
    return build_model(venv, t, 0)


def _results(success: float, exposure: float = 0.0) -> list[EpisodeResult]:
    n = 10
    k = round(success * n)
    return [EpisodeResult(i < k, 10, 10.0, 0, int(exposure), 1.0, 10.0) for i in range(n)]


def test_promotes_when_validation_passes_and_logs_the_stages() -> None:
    model = _model()
    seen: list[int] = []
    logged: list[dict] = []

    def evaluate(workers: int, policy) -> list[EpisodeResult]:  # type: ignore[no-untyped-def]
        seen.append(workers)
        return _results(1.0 if workers == 0 else 0.5)

    cb = CurriculumCallback([0, 1, 2], evaluate, 0.9, 100, 10_000, lambda m, s: logged.append(m))
    model.learn(450, callback=cb)
    assert [s["workers"] for s in cb.log.stages] == [0, 1]  # 1 never passes at 0.5
    assert cb.log.stages[1]["reason"] == "passed" and cb.log.stages[1]["step"] == 100
    assert seen[:2] == [0, 1] and set(seen) == {0, 1}
    assert model.get_env().get_attr("workers") == [1]
    assert any("curriculum/workers" in m for m in logged)


def test_promotes_on_the_step_budget_and_keeps_the_best_final_weights() -> None:
    model = _model()
    calls = {"n": 0}
    snapshots: dict[int, dict] = {}

    def evaluate(workers: int, policy) -> list[EpisodeResult]:  # type: ignore[no-untyped-def]
        calls["n"] += 1
        snapshots[calls["n"]] = {k: v.clone() for k, v in model.policy.state_dict().items()}
        return _results(0.0) if workers == 0 else _results(1.0 if calls["n"] == 3 else 0.5)

    cb = CurriculumCallback([0, 2], evaluate, 0.9, 100, 200, None)
    model.learn(600, callback=cb)
    assert [(s["workers"], s["reason"]) for s in cb.log.stages] == [(0, "start"), (2, "budget")]
    assert cb.log.best is not None and cb.log.best["step"] == 300
    kept = model.policy.state_dict()
    assert all(torch.equal(kept[k], snapshots[3][k]) for k in kept)  # evaluation 3's weights


def test_batched_validation_plays_each_episode_as_alone() -> None:
    """Episodes stepped together (one batched forward a second) end as each played alone."""
    import numpy as np

    from heatfleet.rl.evaluate import model_policy, play, play_batched
    from heatfleet.rl.scenario import sample_episodes

    model = _model()
    model.learn(400)  # past the warm-up: a policy that is neither constant nor untrained
    env = model.get_env().envs[0].unwrapped
    eps = sample_episodes(np.random.default_rng(4), env.runs, env.pairs, 7, env.episode_frames)
    alone = [play(env, ep, model_policy(model)) for ep in eps]
    envs = [PathFollowEnv(env.layouts, env.runs, env.pairs, env.cfg) for _ in eps]
    assert play_batched(envs, eps, model) == alone and len(alone) == 7


def test_map_extractor_shapes() -> None:
    env = PathFollowEnv(
        {"toy": open_layout()}, [empty_run(open_layout(), 200)], {"toy": [("W", "E")]}, env_config()
    )
    space = env.observation_space
    ext = MapExtractor(space, features_dim=64, channels=[8, 16, 16])
    obs = {k: torch.as_tensor(v[None]) for k, v in env.reset(seed=0)[0].items()}
    batch = {k: v.repeat(5, *[1] * (v.dim() - 1)) for k, v in obs.items()}
    assert ext(batch).shape == (5, 64)


def test_training_threads_are_restored_after_the_block() -> None:
    from heatfleet.rl.train import torch_threads

    before = torch.get_num_threads()
    with torch_threads(1):
        assert torch.get_num_threads() == 1
    assert torch.get_num_threads() == before
