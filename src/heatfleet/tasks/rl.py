"""Stage ``rl`` (workflow step 10, seed §5.3): train the Double DQN path follower with the
curriculum over worker counts and evaluate it against the planning baselines (a)–(d) on held-out
runs and held-out layouts.

Inputs: layouts (``data/layouts``), cost maps (``data/costmaps``), simulated runs
(``data/heatmaps/sim``) and, when ``rl.env.forecast`` is ``learned``, a forecaster checkpoint
(``models/forecaster``). Outputs: ``models/rl/policy.pt`` (the Q-network; see
:func:`heatfleet.rl.agent.load_policy`) and ``models/rl/spec.json``;
``reports/rl/`` ``metrics.json`` (headline figures and the issue's targets),
``evaluation.json`` (every episode), ``table.md`` and ``figures/`` (learning curves, the
policies' bars, a GIF of one held-out episode).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from heatfleet.config import HeatfleetConfig, RLConfig
from heatfleet.errors import ConfigError, InputError
from heatfleet.heatmap.runs import RunInfo, find_runs
from heatfleet.io import atomic_dir, write_json_atomic, write_text_atomic
from heatfleet.rl.agent import save_policy
from heatfleet.rl.baselines import baselines
from heatfleet.rl.beliefs import make_beliefs
from heatfleet.rl.env import PathFollowEnv
from heatfleet.rl.evaluate import EpisodeResult, as_rows, compare, markdown, model_policy, play_all
from heatfleet.rl.figures import plot_learning_curves, plot_policies, render_episode
from heatfleet.rl.scenario import (
    Layout,
    Run,
    check_unplanned,
    empty_run,
    load_layout,
    load_run,
    sample_episodes,
    station_pairs,
)
from heatfleet.rl.train import RunPool, torch_threads, train_agent
from heatfleet.split import Split
from heatfleet.tracking import log_run_metrics, model_run

TARGET_SUCCESS = 0.98
TARGET_EXPOSURE_VS_A = 0.5
TARGET_TIME_VS_A = 1.15
"""The issue's targets on held-out episodes with 100 workers."""


def load_layouts(cfg: HeatfleetConfig, root: Path) -> dict[str, Layout]:
    """Every layout that has a cost map, by id."""
    data = root / cfg.paths.data
    costmaps = data / "costmaps"
    if not costmaps.is_dir():
        raise InputError(costmaps, "missing: run `dvc repro costmaps` first")
    keys = sorted(p.name for p in costmaps.iterdir() if p.is_dir())
    return {k: load_layout(data / "layouts", costmaps, k) for k in keys}


@dataclass(frozen=True)
class RLRuns:
    """The RL stage's runs by use (see :func:`split_runs`)."""

    train: list[RunInfo]
    val: list[RunInfo]
    groups: dict[str, list[RunInfo]]


def split_runs(
    infos: list[RunInfo], split: Split, r: RLConfig, layouts: dict[str, Layout]
) -> RLRuns:
    """The split's training and validation runs of the curriculum's worker counts, and the
    evaluation groups of its test runs for the evaluated worker counts:
    ``held_out_runs/n<w>`` (training layouts) and ``held_out_layouts/n<w>`` (``test_layouts``).

    Raises:
        ConfigError: naming the key when a test layout is unknown, a curriculum stage has no
            training or validation run or an evaluated worker count has no test run.
    """
    split.check_layouts(layouts, "layouts with a cost map")
    stages = [i for i in infos if i.n_workers in r.curriculum.workers]
    train, val = split.select(stages, "train"), split.select(stages, "val")
    for role, runs, seeds in (
        ("training", train, split.train_seeds),
        ("validation", val, split.val_seeds),
    ):
        for w in r.curriculum.workers:
            if w and not any(i.n_workers == w for i in runs):
                raise ConfigError(
                    f"rl.curriculum.workers: no {role} run with {w} workers (split seeds "
                    f"{list(seeds)}); simulate that count (sim.worker_counts) or drop the stage"
                )
    groups: dict[str, list[RunInfo]] = {}
    tests = split.select(infos, "test")
    for w in r.evaluate.workers:
        counted = [i for i in tests if i.n_workers == w]
        seen = [i for i in counted if i.layout_id not in split.test_layouts]
        held = [i for i in counted if i.layout_id in split.test_layouts]
        for name, group in (("held_out_runs", seen), ("held_out_layouts", held)):
            if group:
                groups[f"{name}/n{w:03d}"] = group
        if not counted:
            raise ConfigError(f"rl.evaluate.workers: no test run with {w} workers")
    return RLRuns(train, val, groups)


def _load(infos: list[RunInfo], layouts: dict[str, Layout]) -> list[Run]:
    return [load_run(i, layouts[i.layout_id]) for i in infos]


def _pool(
    cfg: HeatfleetConfig, infos: list[RunInfo], layouts: dict[str, Layout], models_dir: Path
) -> RunPool:
    """Loaded runs with their forecast layers, plus an empty run per layout when the curriculum
    starts without workers."""
    runs = _load(infos, layouts)
    if 0 in cfg.rl.curriculum.workers:
        if not runs:
            raise ConfigError(
                "rl.curriculum.workers: a curriculum of empty runs only has no recording to "
                "take the episode length from; add a stage with workers"
            )
        length = max(run.frames.shape[0] for run in runs)
        runs += [empty_run(layouts[k], length) for k in sorted({x.layout_id for x in infos})]
    return RunPool(runs, make_beliefs(cfg.rl.env, runs, layouts, models_dir / "forecaster"))


def headline_group(summary: dict[str, Any]) -> str:
    """The group the targets are measured on: held-out layouts with 100 workers, else the
    held-out layouts with the most workers, else the last group."""
    held = sorted(g for g in summary if g.startswith("held_out_layouts/n"))
    return (
        "held_out_layouts/n100"
        if "held_out_layouts/n100" in summary
        else (held[-1] if held else list(summary)[-1])
    )


def targets(
    summary: dict[str, dict[str, float]], ratios: dict[str, dict[str, float]]
) -> dict[str, Any]:
    """The issue's targets on one evaluation group, with the shortfall where one is missed."""
    agent, a, b = summary["agent"], summary["shortest"], summary["costmap"]
    exp_a = agent["exposure"] / a["exposure"] if a["exposure"] else math.nan
    time_a = ratios["agent"]["time_vs_shortest"]
    out = {
        "success": {
            "value": agent["success"],
            "target": f">= {TARGET_SUCCESS}",
            "met": agent["success"] >= TARGET_SUCCESS,
        },
        "exposure_vs_a": {
            "value": exp_a,
            "target": f"<= {TARGET_EXPOSURE_VS_A}",
            "met": bool(exp_a <= TARGET_EXPOSURE_VS_A),
        },
        "exposure_below_b": {
            "value": agent["exposure"],
            "baseline_b": b["exposure"],
            "met": agent["exposure"] < b["exposure"],
        },
        "time_vs_a": {
            "value": time_a,
            "target": f"<= {TARGET_TIME_VS_A}",
            "met": bool(time_a <= TARGET_TIME_VS_A),
        },
    }
    out["all_met"] = all(v["met"] for v in out.values() if isinstance(v, dict))
    return out


def run_rl(cfg: HeatfleetConfig, root: Path) -> dict[str, Any]:
    """Train the agent, evaluate it beside the baselines, write the policy and the reports."""
    with torch_threads(cfg.rl.train.threads):  # training and evaluation alike, then restored
        return _run_rl(cfg, root)


def _run_rl(cfg: HeatfleetConfig, root: Path) -> dict[str, Any]:
    r = cfg.rl
    layouts = load_layouts(cfg, root)
    infos = find_runs(root / cfg.paths.data / "heatmaps" / "sim")
    sets = split_runs(infos, cfg.split.rule(), r, layouts)
    groups = sets.groups
    check_unplanned([i for g in groups.values() for i in g], layouts)
    pairs = {
        k: station_pairs(lay, r.env.min_path_m, r.env.max_path_m) for k, lay in layouts.items()
    }
    for k, p in pairs.items():
        if not p:
            raise ConfigError(
                f"rl.env.min_path_m / max_path_m leave no start-goal pair on layout {k!r}"
            )
    models_dir = root / cfg.paths.models
    train_pool, val_pool = (
        _pool(cfg, infos_, layouts, models_dir) for infos_ in (sets.train, sets.val)
    )
    params = {**r.train.model_dump(), "forecast": r.env.forecast, "stages": r.curriculum.workers}
    with model_run("double_dqn", params) as logger:
        model, log = train_agent(
            layouts,
            train_pool,
            val_pool,
            pairs,
            r,
            cfg.seed,
            lambda m, step: logger.log_metrics(m, step=step),
        )
        run_id = logger.run_id
    train_infos = sets.train
    summary: dict[str, dict[str, dict[str, float]]] = {}
    ratios: dict[str, dict[str, dict[str, float]]] = {}
    episodes_out: dict[str, Any] = {}
    policies = {"agent": model_policy(model), **baselines(r.baselines)}
    learned_row = r.evaluate.learned_forecast and r.env.forecast == "oracle"
    gif_case = None
    for gi, (group, group_infos) in enumerate(groups.items()):
        runs = _load(group_infos, layouts)
        forecasters = models_dir / "forecaster"
        env = PathFollowEnv(
            layouts, runs, pairs, r.env, make_beliefs(r.env, runs, layouts, forecasters)
        )
        learned = None
        if learned_row:  # the same agent, its forecast layers from the learned forecaster
            lcfg = r.env.model_copy(update={"forecast": "learned"})
            learned = PathFollowEnv(
                layouts, runs, pairs, lcfg, make_beliefs(lcfg, runs, layouts, forecasters)
            )
        eps = sample_episodes(
            np.random.default_rng([cfg.seed, 11, gi]),
            runs,
            pairs,
            r.evaluate.episodes,
            env.episode_frames,
            None,
            max(env.history_s, learned.history_s if learned is not None else 0),
        )
        res: dict[str, list[EpisodeResult]] = play_all(env, eps, policies, desc=group)
        if learned is not None:
            agent = {"agent": policies["agent"]}
            res["agent_learned"] = play_all(learned, eps, agent, desc=f"{group} learned")["agent"]
        summary[group], ratios[group] = compare(res)
        episodes_out[group] = {
            "episodes": [
                {"run": runs[e.run].name, "t0": e.t0, "start": e.start, "goal": e.goal} for e in eps
            ],
            "results": {name: as_rows(v) for name, v in res.items()},
        }
        if gif_case is None or group.startswith("held_out_layouts"):
            gif_case = (env, eps[0], group)
    reports = root / cfg.paths.reports / "rl"
    headline = headline_group(summary)
    with atomic_dir(reports / "figures") as fig:
        plot_learning_curves(log, fig / "learning_curves.png")
        plot_policies(summary, fig / "policies.png")
        env, ep, group = gif_case
        render_episode(
            env,
            ep,
            policies["agent"],
            fig / "episode.gif",
            r.evaluate.gif_seconds,
            title=f"{group}: {ep.start} -> {ep.goal}",
        )
    write_json_atomic(
        reports / "evaluation.json",
        {
            "summary": summary,
            "ratios": ratios,
            "episodes": episodes_out,
            "curriculum": {"stages": log.stages, "evaluations": log.evaluations},
        },
    )
    write_text_atomic(reports / "table.md", markdown(summary, ratios))
    with atomic_dir(models_dir / "rl") as out:
        save_policy(
            out / "policy.pt",
            model,
            {
                "env": r.env.model_dump(),
                "train": r.train.model_dump(),
                "seed": cfg.seed,
                "layouts": sorted({x.layout_id for x in train_infos}),
                "curriculum": log.stages,
                "best_evaluation": log.best,
            },
        )
    rounded = {
        g: {n: {k: round(v, 4) for k, v in m.items()} for n, m in rows.items()}
        for g, rows in summary.items()
    }
    metrics: dict[str, Any] = {
        "train_steps": r.train.timesteps,
        "train_episodes": len(log.episodes),
        "final_stage_workers": log.stages[-1]["workers"],
        "stages": [{k: s[k] for k in ("step", "workers", "reason")} for s in log.stages],
        "headline_group": headline,
        "headline": rounded[headline],
        "targets": targets(summary[headline], ratios[headline]),
        "detail": {"groups": rounded},
    }
    log_run_metrics(run_id, {"evaluation": rounded})
    return metrics
