"""Benchmark: the path-following environment's and Double DQN training's throughput on one core.

Environment: steps per second on the STAR factory (1 m, 100×100) replaying a small-profile run
with 100 workers, oracle forecast layers (the default observation), for random actions and for
following the guidance; also with the learned forecaster's layers (``stgnn_transfer``) computed
live and read from the beliefs cache (stage ``beliefs``), and the planning baselines'
decisions per second ((e) on the cached beliefs), the replanners' fields recomputed around the
robot (their default), over the whole grid, and repaired from the second before. Training:
environment steps per second of ``DoubleDQN.learn`` with the small profile's hyperparameters
(its vectorised environments, its torch threads), after the replay warm-up, with oracle and
with cached learned layers (target: learned at least 80 % of oracle). Medians of ``--repeats``
runs. The quality targets are the ``rl`` stage's (read from ``reports/rl/metrics.json`` when
it exists). Needs ``dvc repro beliefs`` first. Writes ``reports/benchmarks/rl.json``. Run:
``python benchmarks/rl.py``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from _common import machine, median_time

from heatfleet.io import write_json_atomic

ROOT = Path(__file__).resolve().parents[1]
TARGET_ENV_STEPS_S = 2000


def _setup(forecast: str = "oracle", cached: bool = False) -> Any:
    """The small profile's config and an environment replaying the STAR factory's seed-0 run
    with 100 workers, with ``forecast`` layers (learned ones from the beliefs cache when
    ``cached``)."""
    from heatfleet.config import compose, validate
    from heatfleet.rl.agent import replay_env
    from heatfleet.rl.beliefs import CachedBeliefs
    from heatfleet.rl.env import PathFollowEnv
    from heatfleet.workspace import Workspace

    cfg = validate(compose([f"rl.env.forecast={forecast}"], ROOT))
    ws = Workspace.of(cfg, ROOT)
    run = ws.sim_run("star_factory", "n100_s02") / "heatmaps.parquet"  # in the beliefs cache
    live = "none" if cached else forecast
    env = replay_env(ws, [run], cfg.rl.env.model_copy(update={"forecast": live}), False)
    if cached:
        e = cfg.rl.env
        beliefs = CachedBeliefs(env.runs, ws.beliefs, e.forecaster, e.horizons)
        env = PathFollowEnv(env.layouts, env.runs, env.pairs, e, beliefs)
    return cfg, env


def _steps(env: Any, n: int, act: Any) -> None:
    """``n`` steps of ``env`` driven by the policy ``act`` (env, observation -> heading),
    stepped as :func:`heatfleet.rl.evaluate.play` steps it."""
    from heatfleet.rl.evaluate import observes

    obs, _ = env.reset(seed=0)
    for _ in range(n):
        if observes(act):
            obs, _, term, trunc, _ = env.drive(act(env, obs))
        else:
            term, trunc, _ = env.advance(act(env, None))
        if term or trunc:
            obs, _ = env.reset()


def environment(repeats: int, n: int) -> list[dict[str, Any]]:
    """Env steps per second per policy and observation."""
    cfg, env = _setup()
    rng = np.random.default_rng(0)
    rows = []
    cases = {
        "random actions": lambda e, o: e.heading_of(int(rng.integers(e.action_space.n))),
        "follow guidance": lambda e, o: e.heading_of(0),
    }
    for name, act in cases.items():
        t = median_time(repeats, _steps, env, n, act)
        rows.append({"case": name, "forecast": "oracle", "steps_per_s": round(n / t)})
        print(rows[-1], flush=True)
    pol = _baselines(cfg, env)
    pol["replan, whole field"] = _whole_field_replan(cfg)
    repairing = _baselines(cfg, env, "repair")
    pol |= {f"{n}, repaired": repairing[n] for n in ("replan", "replan_oracle", "replan_learned")}
    cases = ("shortest", "replan", "replan, whole field", "replan, repaired", "replan_oracle",
             "replan_oracle, repaired", "replan_learned", "replan_learned, repaired")  # fmt: skip
    for name in cases:
        k = max(n // 10, 20)
        t = median_time(repeats, _steps, env, k, pol[name])
        rows.append({"case": f"baseline {name}", "forecast": "-", "steps_per_s": round(k / t)})
        print(rows[-1], flush=True)
    learned = f"learned ({cfg.rl.env.forecaster})"
    for label, cached, k, reps in (
        ("live", False, max(n // 20, 50), 1),
        ("cached", True, n, repeats),
    ):
        _, lenv = _setup("learned", cached)
        t = median_time(reps, _steps, lenv, k, lambda e, o: e.heading_of(0))
        rows.append({"case": "follow guidance", "forecast": f"{learned}, {label}",
                     "steps_per_s": round(k / t)})  # fmt: skip
        print(rows[-1], flush=True)
    return rows


def _whole_field_replan(cfg: Any) -> Any:
    """Baseline (c) with its field solved over the whole grid every second (as before the
    replanners settled it only around the robot: the same headings, for the comparison)."""
    from heatfleet.planning.costmap import worker_cost
    from heatfleet.rl.baselines import FieldFollower
    from heatfleet.rl.env import closed_field

    c = cfg.rl.baselines.occupied_cost
    return FieldFollower(
        lambda e: closed_field(
            e.layout, e.layout.cost + worker_cost(e.run.frames[e.t], c), e.goal, e.closure
        )
    )


def _baselines(cfg: Any, env: Any, replan: str = "recompute") -> Any:
    """The baselines (a)–(e), (e) on the cached beliefs of ``env``'s runs, the replanners'
    fields recomputed or repaired (``replan``)."""
    from heatfleet.rl.baselines import baselines
    from heatfleet.rl.beliefs import CachedBeliefs
    from heatfleet.workspace import Workspace

    ws = Workspace.of(cfg, ROOT)
    cached = CachedBeliefs(env.runs, ws.beliefs, cfg.rl.env.forecaster, cfg.rl.beliefs.horizons)
    return baselines(cfg.rl.baselines.model_copy(update={"replan": replan}), cached)


def training(repeats: int, n: int) -> dict[str, Any]:
    """Training throughput (environment steps per second of ``learn``) with oracle layers and
    with learned ones read from the beliefs cache, their runs interleaved (the machine's
    speed drifts by tens of per cent over minutes: interleaved, both see the same drift)."""
    cases = {"oracle": ("oracle", False), "learned_cached": ("learned", True)}
    times: dict[str, list[float]] = {name: [] for name in cases}
    for k in range(repeats):
        for name, (forecast, cached) in cases.items():
            times[name].append(_learn_time(n, forecast, cached, k))
            print({"forecast": name, "repeat": k, "train_steps_per_s": round(n / times[name][-1])})
    cfg, _ = _setup()
    t = cfg.rl.train
    out: dict[str, Any] = {
        name: {
            "n_envs": t.n_envs,
            "train_freq": t.train_freq,
            "batch_size": t.batch_size,
            "threads": t.threads,
            "steps": n,
            "train_steps_per_s": round(n / float(np.median(ts))),
        }
        for name, ts in times.items()
    }
    pairs = [o / c for o, c in zip(times["oracle"], times["learned_cached"], strict=True)]
    out["learned_vs_oracle"] = round(float(np.median(pairs)), 3)  # per interleaved pair
    return out


def _learn_time(n: int, forecast: str, cached: bool, seed: int) -> float:
    """Seconds of ``n`` steps of ``DoubleDQN.learn`` with the small profile's hyperparameters
    (its vectorised environments, its torch threads) on ``forecast`` layers (learned ones from
    the cache when ``cached``), after the replay warm-up."""
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    from heatfleet.rl.train import build_model

    cfg, _ = _setup()
    t = cfg.rl.train
    torch.set_num_threads(t.threads)
    venv = DummyVecEnv([lambda: Monitor(_setup(forecast, cached)[1]) for _ in range(t.n_envs)])
    model = build_model(venv, t.model_copy(update={"learning_starts": 1000}), seed)
    model.learn(1000)  # the replay warm-up, no gradient steps
    start = time.perf_counter()
    model.learn(n, reset_num_timesteps=False)
    took = time.perf_counter() - start
    torch.set_num_threads(1)
    return took


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--train-steps", type=int, default=10000)
    ap.add_argument("--out", type=Path, default=ROOT / "reports" / "benchmarks" / "rl.json")
    args = ap.parse_args()
    torch.set_num_threads(1)
    env_rows = environment(args.repeats, args.steps)
    stage = ROOT / "reports" / "rl" / "metrics.json"
    result = {
        "machine": machine(),
        "torch": torch.__version__,
        "target_env_steps_per_s": TARGET_ENV_STEPS_S,
        "environment": env_rows,
        "training": training(max(2, args.repeats // 2 + 1), args.train_steps),
        "quality_targets": json.loads(stage.read_text())["targets"] if stage.is_file() else None,
    }
    write_json_atomic(args.out, result)
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
