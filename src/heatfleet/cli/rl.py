"""heatfleet rl …: the RL path follower beside the baselines, and its episodes drawn."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from heatfleet.cli._common import (
    DataOpt,
    FollowerOpt,
    ModelsOpt,
    PolicyOpt,
    SeedOpt,
    configured,
    guard,
)
from heatfleet.errors import InputError
from heatfleet.followers import AGENT, REFERENCE

app = typer.Typer(
    help="The RL path follower: evaluate against the baselines, render an episode.",
    no_args_is_help=True,
)


@app.command("evaluate")
@guard
def rl_evaluate(
    runs: Annotated[list[Path], typer.Argument(help="heatmaps.parquet runs to replay.")],
    policy: PolicyOpt = None,
    data: DataOpt = Path("data"),
    models: ModelsOpt = Path("models"),
    episodes: Annotated[int, typer.Option(min=1, help="Episodes (round robin over runs).")] = 20,
    seed: SeedOpt = 0,
    with_baselines: Annotated[
        bool, typer.Option("--baselines/--no-baselines", help="Also play (a)-(e).")
    ] = True,
    out: Annotated[Path | None, typer.Option(help="Write every episode as JSON here.")] = None,
) -> None:
    """Play the agent (and the planning baselines) on the same random episodes of the runs
    given; print the comparison table."""
    from heatfleet.io import write_json_atomic
    from heatfleet.rl.agent import load_policy, replay_env, replay_episodes, replay_policies
    from heatfleet.rl.evaluate import as_rows, compare, markdown, play_all
    from heatfleet.workspace import Workspace

    ws = Workspace.from_data(data, models)
    model, env_cfg = load_policy(policy or ws.rl_policy)
    env = replay_env(ws, runs, env_cfg, evaluated=True)
    policies = replay_policies(model, env, ws, configured([]).rl if with_baselines else None)
    res = play_all(env, replay_episodes(env, episodes, seed), policies)
    reference = REFERENCE if with_baselines else AGENT
    summary, ratios = compare(res, reference)
    typer.echo(markdown({"replay": summary}, {"replay": ratios}, reference))
    if out is not None:
        results = {k: as_rows(v) for k, v in res.items()}
        write_json_atomic(out, {"summary": summary, "ratios": ratios, "results": results})
        typer.echo(f"wrote {out}")


# over 8 arguments: one per typer option (see the note in heatfleet.cli._common)
@app.command("render")
@guard
def rl_render(
    run: Annotated[Path, typer.Argument(help="A heatmaps.parquet run to replay.")],
    out: Annotated[Path, typer.Option(help="The GIF to write.")],
    start: Annotated[str | None, typer.Option(help="Start station (default: random).")] = None,
    goal: Annotated[str | None, typer.Option(help="Goal station (default: random).")] = None,
    t0: Annotated[
        int | None, typer.Option(help="First second of the run (default: random).")
    ] = None,
    follower: FollowerOpt = AGENT,
    seconds: Annotated[int, typer.Option(min=1, help="Seconds shown at most.")] = 120,
    policy: PolicyOpt = None,
    data: DataOpt = Path("data"),
    models: ModelsOpt = Path("models"),
    seed: SeedOpt = 0,
) -> None:
    """GIF of one episode: the robot, the workers' heatmap and the forecast layer."""
    import json

    from heatfleet.rl.agent import chosen_episode, load_policy, replay_env, replay_policies
    from heatfleet.rl.figures import render_episode
    from heatfleet.workspace import Workspace

    name = follower or AGENT
    ws = Workspace.from_data(data, models)
    model, env_cfg = load_policy(policy or ws.rl_policy)
    env = replay_env(ws, [run], env_cfg, evaluated=False)
    ep = chosen_episode(env, seed, start, goal, t0)
    every = replay_policies(model, env, ws, configured([]).rl)
    if name not in every:
        raise InputError(ws.forecaster_models, f"--follower {name}: no forecaster checkpoint")
    play = every[name]
    info = render_episode(env, ep, play, out, seconds, title=f"{name}: {ep.start} -> {ep.goal}")
    keys = ("is_success", "occupied_s", "exposure", "path_m")
    typer.echo(json.dumps({k: info.get(k) for k in keys}))
    typer.echo(f"wrote {out}")


@app.command("compare")
@guard
def rl_compare(
    sweep_dirs: Annotated[
        list[Path], typer.Argument(help="Hydra multirun folders of rl jobs (read together).")
    ],
    out: Annotated[
        Path | None, typer.Option(help="Markdown file (default <first sweep>/seeds.md).")
    ] = None,
) -> None:
    """Every policy's figures over the sweeps' training seeds (mean ± sd [range]) per variant,
    and, when the variants played the same episodes, their ablation table; writes the tables
    and the numbers (``.json`` beside them)."""
    from heatfleet.io import write_json_atomic, write_text_atomic
    from heatfleet.rl.compare import (
        ablation_table,
        collect_jobs,
        same_episodes,
        seed_statistics,
        seeds_table,
    )

    jobs = collect_jobs(*sweep_dirs)
    stats = seed_statistics(jobs)
    text = seeds_table(stats)
    note = ""
    if len(stats) > 1:
        if same_episodes(jobs):
            text = ablation_table(stats) + "\n" + text
            note = "; ablation table first"
        else:
            note = "; no ablation table: the variants' baselines differ (other episodes)"
            text += "\nNo ablation table: the variants' baselines differ (other episodes).\n"
    dst = out or sweep_dirs[0] / "seeds.md"
    write_text_atomic(dst, text)
    write_json_atomic(dst.with_suffix(".json"), stats)
    typer.echo(f"{len(jobs)} job(s), {len(stats)} variant(s){note}; wrote {dst}")
