"""Stage ``rl`` (workflow step 10, STAR §5.3): train the Double DQN path follower with the
curriculum over worker counts and evaluate it against the planning baselines (a)–(e) on held-out
runs and held-out layouts.

Inputs: layouts (``data/layouts``), cost maps (``data/costmaps``), simulated runs
(``data/heatmaps/sim``) and the learned forecaster's cached beliefs (``data/beliefs``, stage
``beliefs``: the learned layers and replanner (e) read them). Outputs: ``models/rl/policy.pt``
(the Q-network; see :func:`heatfleet.rl.agent.load_policy`) and ``models/rl/spec.json``;
``reports/rl/`` ``metrics.json`` (headline figures and the acceptance targets of :func:`targets`),
``evaluation.json`` (every episode), ``table.md`` and ``figures/`` (learning curves, the
policies' bars, a GIF of one held-out episode). The policy is also logged as an MLflow model of
the training's run (observations in, actions out).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from heatfleet.config import HeatfleetConfig, RLConfig
from heatfleet.errors import ConfigError, InputError
from heatfleet.followers import (
    AGENT,
    AGENT_LEARNED,
    BASELINES,
    COSTMAP,
    FOLLOWERS,
    REPLAN_LEARNED,
    SHORTEST,
)
from heatfleet.heatmap.runs import RecordedRun, find_runs
from heatfleet.io import atomic_dir, write_json_atomic, write_text_atomic
from heatfleet.rl.agent import build_policy, q_net_state, save_policy
from heatfleet.rl.baselines import baselines
from heatfleet.rl.beliefs import CachedBeliefs, make_beliefs, read_meta
from heatfleet.rl.curriculum import CurriculumLog
from heatfleet.rl.env import PathFollowEnv
from heatfleet.rl.evaluate import (
    TIME_RATIO,
    EpisodeResult,
    Policy,
    as_rows,
    compare,
    markdown,
    model_policy,
    play_all,
)
from heatfleet.rl.figures import plot_learning_curves, plot_policies, render_episode
from heatfleet.rl.scenario import (
    Episode,
    PlanningLayout,
    RunFrames,
    check_unplanned,
    empty_run,
    load_layout,
    load_run,
    sample_episodes,
    station_pairs,
)
from heatfleet.rl.train import RunPool, log_policy_model, torch_threads, train_agent
from heatfleet.split import Split
from heatfleet.tasks import in_parallel
from heatfleet.tracking import log_run_metrics, model_run
from heatfleet.workspace import Workspace

logger = logging.getLogger(__name__)

# The acceptance targets of the agent on held-out episodes with 100 workers (:func:`targets`)
TARGET_SUCCESS = 0.98
"""The least share of episodes the agent finishes."""
TARGET_EXPOSURE_VS_A = 0.5
"""The most exposure the agent may have, as a share of baseline (a)'s."""
TARGET_TIME_VS_A = 1.15
"""The most time the agent may take, as a ratio to baseline (a)'s (paired over episodes)."""
HEADLINE = ("success", "exposure", "time_s")
"""The figures of every policy that ``metrics.json`` shows (all of them: ``detail.json``)."""


def load_layouts(ws: Workspace) -> dict[str, PlanningLayout]:
    """Every layout of ``ws`` that has a cost map, by id."""
    if not ws.costmaps.is_dir():
        raise InputError(ws.costmaps, "missing: run `dvc repro costmaps` first")
    keys = sorted(p.name for p in ws.costmaps.iterdir() if p.is_dir())
    return {k: load_layout(ws.layouts, ws.costmaps, k) for k in keys}


@dataclass(frozen=True)
class RLRuns:
    """The RL stage's runs by use (see :func:`split_runs`)."""

    train: list[RecordedRun]
    val: list[RecordedRun]
    groups: dict[str, list[RecordedRun]]


def split_runs(
    infos: list[RecordedRun], split: Split, r: RLConfig, layouts: dict[str, PlanningLayout]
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
    groups: dict[str, list[RecordedRun]] = {}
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


def _load(infos: list[RecordedRun], layouts: dict[str, PlanningLayout]) -> list[RunFrames]:
    return [load_run(i, layouts[i.layout_id]) for i in infos]


def _pool(
    cfg: HeatfleetConfig,
    infos: list[RecordedRun],
    layouts: dict[str, PlanningLayout],
    ws: Workspace,
) -> RunPool:
    """Loaded runs with their forecast layers (learned ones from the beliefs cache), plus an
    empty run per layout when the curriculum starts without workers."""
    runs = _load(infos, layouts)
    if 0 in cfg.rl.curriculum.workers:
        if not runs:
            raise ConfigError(
                "rl.curriculum.workers: a curriculum of empty runs only has no recording to "
                "take the episode length from; add a stage with workers"
            )
        length = max(run.frames.shape[0] for run in runs)
        runs += [empty_run(layouts[k], length) for k in sorted({x.layout_id for x in infos})]
    return RunPool(runs, make_beliefs(cfg.rl.env, runs, layouts, ws.forecaster_models, ws.beliefs))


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
    """The acceptance targets (:data:`TARGET_SUCCESS`, :data:`TARGET_EXPOSURE_VS_A`, less
    exposure than baseline (b), :data:`TARGET_TIME_VS_A`) on one evaluation group, with the
    shortfall where one is missed."""
    agent, a, b = summary[AGENT], summary[SHORTEST], summary[COSTMAP]
    exp_a = agent["exposure"] / a["exposure"] if a["exposure"] else math.nan
    time_a = ratios[AGENT][TIME_RATIO]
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


@dataclass(frozen=True)
class Setup:
    """What training and evaluation share: layouts with cost maps, the runs by use, and the
    start-goal pairs of every layout."""

    layouts: dict[str, PlanningLayout]
    runs: RLRuns
    pairs: dict[str, list[tuple[str, str]]]


@dataclass(frozen=True)
class PlayJob:
    """Policies to play on one evaluation group's episodes in a worker process; ``learned``:
    with the learned forecaster's layers instead of ``rl.env.forecast``'s."""

    group: str
    infos: list[RecordedRun]
    episodes: list[Episode]
    policies: tuple[str, ...]
    learned: bool


Shown = tuple[PathFollowEnv, Episode, str]
"""The episode the GIF shows: its environment, the episode, its group."""


@dataclass(frozen=True)
class Evaluation:
    """Every group's summary, paired time ratios and episode records (the episodes and every
    policy's results), and the episode the GIF shows."""

    summary: dict[str, dict[str, dict[str, float]]]
    ratios: dict[str, dict[str, dict[str, float]]]
    episodes: dict[str, Any]
    shown: Shown


def run_rl(cfg: HeatfleetConfig, root: Path) -> dict[str, Any]:
    """Train the agent, evaluate it beside the baselines, write the policy and the reports."""
    ws = Workspace.of(cfg, root)
    with torch_threads(cfg.rl.train.threads):  # training and evaluation alike, then restored
        setup = prepare(cfg, ws)
        model, log, run_id = _train(cfg, ws, setup)
        q_net = q_net_state(model)
        agent = build_policy(cfg.rl.env, cfg.rl.train, q_net)
        ev = evaluate(cfg, ws, setup, q_net)
        _write_reports(cfg.rl, ws, log, ev, model_policy(agent))
        _save(cfg, ws, model, log, setup)
        _log_model(cfg.rl, ws, run_id)
    return _metrics(cfg.rl, log, ev, run_id)


def prepare(cfg: HeatfleetConfig, ws: Workspace) -> Setup:
    """Load the layouts of ``ws``, split its runs (:func:`split_runs`), check that no evaluated
    run built a cost map, and find every layout's start-goal pairs.

    Raises:
        ConfigError: when ``rl.env``'s path lengths leave a layout without a pair (and see
            :func:`split_runs`).
        InputError: when an evaluated run built its layout's cost map.
    """
    r = cfg.rl
    layouts = load_layouts(ws)
    infos = find_runs(ws.sim_heatmaps)
    sets = split_runs(infos, cfg.split.rule(), r, layouts)
    check_unplanned([i for g in sets.groups.values() for i in g], layouts)
    pairs = {
        k: station_pairs(lay, r.env.min_path_m, r.env.max_path_m) for k, lay in layouts.items()
    }
    for k, p in pairs.items():
        if not p:
            raise ConfigError(
                f"rl.env.min_path_m / max_path_m leave no start-goal pair on layout {k!r}"
            )
    logger.info(
        "rl: %d layouts; %d training, %d validation runs; %d evaluation groups (%d runs)",
        len(layouts), len(sets.train), len(sets.val), len(sets.groups),
        sum(len(g) for g in sets.groups.values()),
    )  # fmt: skip
    return Setup(layouts, sets, pairs)


def _train(cfg: HeatfleetConfig, ws: Workspace, setup: Setup) -> tuple[Any, CurriculumLog, str]:
    """The curriculum's training under an MLflow model run: the model, its log, the run id."""
    r = cfg.rl
    train_pool, val_pool = (
        _pool(cfg, infos, setup.layouts, ws) for infos in (setup.runs.train, setup.runs.val)
    )
    params = {**r.train.model_dump(), "forecast": r.env.forecast, "stages": r.curriculum.workers}
    with model_run("double_dqn", params) as run_logger:
        model, log = train_agent(
            setup.layouts,
            train_pool,
            val_pool,
            setup.pairs,
            r,
            cfg.seed,
            lambda m, step: run_logger.log_metrics(m, step=step),
        )
        return model, log, run_logger.run_id


def _group_env(
    cfg: RLConfig, ws: Workspace, setup: Setup, runs: list[RunFrames], learned: bool
) -> PathFollowEnv:
    """An environment over ``runs`` with ``rl.env``'s forecast layers, or the learned
    forecaster's (from the beliefs cache of ``ws``) when ``learned``."""
    env_cfg = cfg.env.model_copy(update={"forecast": "learned"}) if learned else cfg.env
    beliefs = make_beliefs(env_cfg, runs, setup.layouts, ws.forecaster_models, ws.beliefs)
    return PathFollowEnv(setup.layouts, runs, setup.pairs, env_cfg, beliefs)


def play_jobs(
    cfg: HeatfleetConfig, ws: Workspace, setup: Setup
) -> tuple[list[PlayJob], dict[str, list[dict[str, Any]]], Shown]:
    """The evaluation's jobs (per group: the learned forecaster's policies — replanner (e) and,
    when ``rl.evaluate.learned_forecast`` asks for it, the agent on learned layers — then every
    other policy), each group's episodes sampled once for all (with their records, by group),
    late enough for the learned forecaster's history, and the GIF's case (the first episode of
    the last held-out-layout group, else of the first group)."""
    r = cfg.rl
    learned_row = r.evaluate.learned_forecast and r.env.forecast == "oracle"
    own = (AGENT, *(n for n in BASELINES if n != REPLAN_LEARNED))
    first: list[PlayJob] = []
    rest: list[PlayJob] = []
    records: dict[str, list[dict[str, Any]]] = {}
    shown: Shown | None = None
    for gi, (group, infos) in enumerate(setup.runs.groups.items()):
        runs = _load(infos, setup.layouts)
        env = _group_env(r, ws, setup, runs, learned=False)
        history = max(env.history_s, int(read_meta(ws.beliefs)["q"]))
        rng = np.random.default_rng([r.evaluate.seed, 11, gi])
        eps = sample_episodes(rng, runs, setup.pairs, r.evaluate.episodes, env.episode_frames,
                              None, history)  # fmt: skip
        records[group] = [
            {"run": runs[e.run].name, "t0": e.t0, "start": e.start, "goal": e.goal} for e in eps
        ]
        learned = (AGENT, REPLAN_LEARNED) if learned_row else (REPLAN_LEARNED,)
        first.append(PlayJob(group, infos, eps, learned, learned=learned_row))
        rest.append(PlayJob(group, infos, eps, own, learned=False))
        if shown is None or group.startswith("held_out_layouts"):
            shown = (env, eps[0], group)
    assert shown is not None  # split_runs leaves at least one evaluation group
    return [*first, *rest], records, shown


def _play_job(
    cfg: HeatfleetConfig, ws: Workspace, setup: Setup, job: PlayJob, q_net: dict[str, Any]
) -> dict[str, list[EpisodeResult]]:
    """One job in a worker process (one torch thread: the jobs share the cores): load the
    group's runs, play its policies on its episodes (the agent of a ``learned`` job as
    :data:`~heatfleet.followers.AGENT_LEARNED`)."""
    r = cfg.rl
    with torch_threads(1):
        runs = _load(job.infos, setup.layouts)
        env = _group_env(r, ws, setup, runs, job.learned)
        cached = CachedBeliefs(runs, ws.beliefs, r.env.forecaster, r.beliefs.horizons)
        every = {AGENT: model_policy(build_policy(r.env, r.train, q_net)),
                 **baselines(r.baselines, cached)}  # fmt: skip
        desc = f"{job.group}{' learned' if job.learned else ''}"
        out = play_all(env, job.episodes, {n: every[n] for n in job.policies}, desc=desc)
    return {AGENT_LEARNED if job.learned and n == AGENT else n: v for n, v in out.items()}


def evaluate(
    cfg: HeatfleetConfig, ws: Workspace, setup: Setup, q_net: dict[str, Any]
) -> Evaluation:
    """Every policy on every evaluation group's episodes (the same episodes for all), jobs in
    ``rl.evaluate.n_jobs`` processes; the agent with learned layers is row
    :data:`~heatfleet.followers.AGENT_LEARNED`."""
    jobs, records, shown = play_jobs(cfg, ws, setup)
    outputs = in_parallel(
        _play_job, [(cfg, ws, setup, job, q_net) for job in jobs], cfg.rl.evaluate.n_jobs,
        "loky", "rl evaluation", "job",
    )  # fmt: skip
    merged: dict[str, dict[str, list[EpisodeResult]]] = {g: {} for g in setup.runs.groups}
    for job, res in zip(jobs, outputs, strict=True):
        merged[job.group].update(res)
    order = (*FOLLOWERS, AGENT_LEARNED)
    results = {g: {n: res[n] for n in order if n in res} for g, res in merged.items()}
    summary: dict[str, dict[str, dict[str, float]]] = {}
    ratios: dict[str, dict[str, dict[str, float]]] = {}
    episodes: dict[str, Any] = {}
    for group, res in results.items():
        summary[group], ratios[group] = compare(res)
        results_rows = {name: as_rows(v) for name, v in res.items()}
        episodes[group] = {"episodes": records[group], "results": results_rows}
    return Evaluation(summary, ratios, episodes, shown)


def _write_reports(
    r: RLConfig, ws: Workspace, log: CurriculumLog, ev: Evaluation, agent: Policy
) -> None:
    """``reports/rl``: the figures (learning curves, policy bars, the GIF of the agent on the
    shown episode), ``evaluation.json`` and ``table.md``."""
    reports = ws.report("rl")
    env, ep, group = ev.shown
    with atomic_dir(ws.figures("rl")) as fig:
        plot_learning_curves(log, fig / "learning_curves.png")
        plot_policies(ev.summary, fig / "policies.png")
        render_episode(env, ep, agent, fig / "episode.gif", r.evaluate.gif_seconds,
                       title=f"{group}: {ep.start} -> {ep.goal}")  # fmt: skip
    write_json_atomic(
        reports / "evaluation.json",
        {
            "summary": ev.summary,
            "ratios": ev.ratios,
            "episodes": ev.episodes,
            "curriculum": {"stages": log.stages, "evaluations": log.evaluations},
        },
    )
    write_text_atomic(reports / "table.md", markdown(ev.summary, ev.ratios))


def _save(
    cfg: HeatfleetConfig, ws: Workspace, model: Any, log: CurriculumLog, setup: Setup
) -> None:
    """``models/rl``: the policy and its spec."""
    r = cfg.rl
    with atomic_dir(ws.rl_models) as out:
        save_policy(
            out / ws.rl_policy.name,
            model,
            {
                "env": r.env.model_dump(),
                "train": r.train.model_dump(),
                "seed": cfg.seed,
                "layouts": sorted({x.layout_id for x in setup.runs.train}),
                "curriculum": log.stages,
                "best_evaluation": log.best,
            },
        )


def _log_model(r: RLConfig, ws: Workspace, run_id: str) -> None:
    """The saved policy as an MLflow model of the training run
    (:func:`~heatfleet.rl.train.log_policy_model`)."""
    start = time.perf_counter()
    log_policy_model(run_id, ws.rl_policy, r.env)
    logger.info("rl: policy logged as an MLflow model in %.2f s", time.perf_counter() - start)


def _metrics(r: RLConfig, log: CurriculumLog, ev: Evaluation, run_id: str) -> dict[str, Any]:
    """The stage's metrics (headline group, its figures and the targets; every group under
    ``detail``), also logged to the training's MLflow run."""
    rounded = {
        g: {n: {k: round(v, 4) for k, v in m.items()} for n, m in rows.items()}
        for g, rows in ev.summary.items()
    }
    headline = headline_group(ev.summary)
    log_run_metrics(run_id, {"evaluation": rounded})
    return {
        "train_steps": r.train.timesteps,
        "train_episodes": len(log.episodes),
        "final_stage_workers": log.stages[-1]["workers"],
        "headline_group": headline,
        "headline": {n: {k: m[k] for k in HEADLINE} for n, m in rounded[headline].items()},
        "targets": targets(ev.summary[headline], ev.ratios[headline]),
        "detail": {
            "stages": [{k: s[k] for k in ("step", "workers", "reason")} for s in log.stages],
            "groups": rounded,
        },
    }
