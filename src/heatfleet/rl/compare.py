"""The ``rl`` stage over training seeds and variants, from a Hydra multirun (``python -m
heatfleet.sweep -m stage=rl seed=0,1,2 …``, README): jobs whose overrides differ only in ``seed``
are one variant, and each policy's figures are given as mean ± sample standard deviation and
range over its seeds. Every job draws its evaluation episodes with ``rl.evaluate.seed``, not the
training seed, so all play the same episodes: the planning baselines' rows must then agree
across the seeds of a variant (checked), and the agents' spread is the training's alone. When
they agree across the variants too (an ablation of the agent alone: its observation, actions,
reward or training), :func:`ablation_table` puts every variant's agent in one table per
evaluation group, beside the baselines and relative to the agent without forecast layers."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

from heatfleet import sweep_jobs
from heatfleet.errors import InputError
from heatfleet.followers import AGENT, AGENT_LEARNED, FOLLOWERS, POLICY_LABELS, REFERENCE
from heatfleet.rl.evaluate import TIME_RATIO
from heatfleet.sweep_jobs import Job, spread, spread_cell, variant

FIGURES = ("success", "exposure", TIME_RATIO)
"""The figures the table gives per policy."""
TRAINED = (AGENT, AGENT_LEARNED)
"""The rows that depend on the training seed (the others must agree across seeds)."""
NO_FORECAST = "rl.env.forecast=none"
"""The override of the variant an ablation measures the forecast layers' use against (with
``rl.env.reward.entry=0`` beside it where the entry penalty is on: it reads the layers)."""

Stats = dict[str, dict[str, dict[str, dict[str, dict[str, float]]]]]
"""``{variant: {group: {policy: {figure: {"mean", "sd", "min", "max", "n"}}}}}``."""


def collect_jobs(*sweep_dirs: str | Path) -> list[Job]:
    """Every ``rl`` job under each of ``sweep_dirs`` (:func:`heatfleet.sweep_jobs.collect_jobs`),
    with its ``rl`` config section."""
    return [j for d in sweep_dirs for j in sweep_jobs.collect_jobs(d, "rl", "rl", "rl")]


def seed_statistics(jobs: Sequence[Job]) -> Stats:
    """Each variant's figures over its jobs (:data:`Stats`).

    Raises:
        InputError: naming a job folder whose baselines differ from its variant's first job's
            (the jobs did not play the same episodes).
    """
    by_variant: dict[str, list[Job]] = defaultdict(list)
    for job in jobs:
        by_variant[variant(job)].append(job)
    out: Stats = {}
    for name, group_jobs in by_variant.items():
        _check_same_episodes(group_jobs)
        out[name] = {}
        first = group_jobs[0].results
        for group, summary in first["summary"].items():
            policies = [p for p in (*FOLLOWERS, AGENT_LEARNED) if p in summary]
            out[name][group] = {
                policy: {
                    k: spread([_figure(j, group, policy, k) for j in group_jobs]) for k in FIGURES
                }
                for policy in policies
            }
    return out


def _figure(job: Job, group: str, policy: str, key: str) -> float:
    if key == TIME_RATIO:
        return float(job.results["ratios"][group][policy][key])
    return float(job.results["summary"][group][policy][key])


def same_episodes(jobs: Sequence[Job]) -> bool:
    """Whether every job's baselines played as the first job's (the same episodes)."""
    try:
        _check_same_episodes(jobs)
    except InputError:
        return False
    return True


def _check_same_episodes(jobs: Sequence[Job]) -> None:
    """The baselines' summaries of every job equal the first job's."""
    ref = jobs[0].results["summary"]
    for job in jobs[1:]:
        for group, policies in ref.items():
            for policy, m in policies.items():
                if policy in TRAINED:
                    continue
                other = job.results["summary"].get(group, {}).get(policy)
                if other != m:
                    raise InputError(
                        job.folder,
                        f"{group} {policy}: its baseline differs from {jobs[0].folder.name}'s "
                        "(other episodes: the jobs must share rl.evaluate.seed)",
                    )


def seeds_table(stats: Stats) -> str:
    """Markdown: per variant and evaluation group, every policy's mean ± sd [min – max] over
    the seeds (the baselines, identical in every seed, with their single value)."""
    lines = ["# RL follower over training seeds", ""]
    heads = " | ".join(FIGURES)
    for name, groups in stats.items():
        for group, policies in groups.items():
            n = max(int(s["n"]) for p in policies.values() for s in p.values())
            seeds = f"{n} seed{'s' if n != 1 else ''}"
            lines += [f"## {name}: {group} ({seeds})", "", f"| policy | {heads} |",
                      "|---|" + "---|" * len(FIGURES)]  # fmt: skip
            for policy, figs in policies.items():
                cells = [spread_cell(figs[k], policy in TRAINED) for k in FIGURES]
                label = POLICY_LABELS.get(policy, policy)
                lines.append(f"| {label} | {' | '.join(cells)} |")
            lines.append("")
    lines.append(f"Time relative to {POLICY_LABELS[REFERENCE]} (paired over episodes).")
    return "\n".join(lines) + "\n"


def ablation_table(stats: Stats) -> str:
    """Markdown: per evaluation group, every variant's trained rows (mean ± sd over its seeds),
    their exposure relative to the :data:`NO_FORECAST` variant's agent (where there is one),
    then the baselines once. Only meaningful when every variant played the same episodes
    (:func:`same_episodes`)."""
    first = next(iter(stats.values()))
    heads = " | ".join(FIGURES)
    lines = ["# RL follower ablations (the same episodes for every variant)", ""]
    for group in first:
        ref = _no_forecast(stats).get(group, {}).get(AGENT, {}).get("exposure")
        lines += [f"## {group}", "", f"| variant | policy | seeds | {heads} | vs no forecast |",
                  "|---|---|---|" + "---|" * (len(FIGURES) + 1)]  # fmt: skip
        for name, groups in stats.items():
            for policy in TRAINED:
                if policy in groups.get(group, {}):
                    lines.append(_ablation_row(name, policy, groups[group][policy], ref))
        lines += [_ablation_row("(baseline)", p, figs, ref)
                  for p, figs in first[group].items() if p not in TRAINED]  # fmt: skip
        lines.append("")
    lines += [f"Time relative to {POLICY_LABELS[REFERENCE]} (paired over episodes); vs no "
              f"forecast: mean exposure over the agent's with {NO_FORECAST}."]  # fmt: skip
    return "\n".join(lines) + "\n"


def _no_forecast(stats: Stats) -> dict[str, dict[str, dict[str, dict[str, float]]]]:
    """The first variant with the :data:`NO_FORECAST` override (empty when there is none)."""
    return next((v for name, v in stats.items() if NO_FORECAST in name.split(" ")), {})


def _ablation_row(
    name: str, policy: str, figs: dict[str, dict[str, float]], ref: dict[str, float] | None
) -> str:
    trained = policy in TRAINED
    cells = " | ".join(spread_cell(figs[k], trained) for k in FIGURES)
    rel = f"{figs['exposure']['mean'] / ref['mean']:.3f}" if ref else "n/a"
    seeds = int(figs["exposure"]["n"]) if trained else "-"
    return f"| {name} | {POLICY_LABELS.get(policy, policy)} | {seeds} | {cells} | {rel} |"
