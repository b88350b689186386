"""heatfleet rl …: the RL path follower beside the baselines, and its episodes drawn."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from heatfleet.cli._common import DataOpt, ModelsOpt, PolicyOpt, guard
from heatfleet.errors import InputError

app = typer.Typer(
    help="The RL path follower: evaluate against the baselines, render an episode.",
    no_args_is_help=True,
)


@app.command("evaluate")
@guard
def rl_evaluate(
    runs: Annotated[list[Path], typer.Argument(help="heatmaps.parquet runs to replay.")],
    policy: PolicyOpt = Path("models/rl/policy.pt"),
    data: DataOpt = Path("data"),
    models: ModelsOpt = Path("models"),
    episodes: Annotated[int, typer.Option(min=1, help="Episodes (round robin over runs).")] = 20,
    seed: Annotated[int, typer.Option(help="Seed of the episodes drawn.")] = 0,
    with_baselines: Annotated[
        bool, typer.Option("--baselines/--no-baselines", help="Also play (a)-(d).")
    ] = True,
    out: Annotated[Path | None, typer.Option(help="Write every episode as JSON here.")] = None,
) -> None:
    """Play the agent (and the planning baselines) on the same random episodes of the runs
    given; print the comparison table."""
    import numpy as np

    from heatfleet.config import compose, validate
    from heatfleet.io import write_json_atomic
    from heatfleet.rl.agent import load_policy, replay_env
    from heatfleet.rl.baselines import baselines
    from heatfleet.rl.evaluate import as_rows, compare, markdown, model_policy, play_all
    from heatfleet.rl.scenario import sample_episodes

    model, env_cfg = load_policy(policy)
    env = replay_env(data, models, runs, env_cfg, evaluated=True)
    eps = sample_episodes(
        np.random.default_rng(seed),
        env.runs,
        env.pairs,
        episodes,
        env.episode_frames,
        None,
        env.history_s,
    )
    policies = {"agent": model_policy(model)}
    if with_baselines:
        policies.update(baselines(validate(compose()).rl.baselines))
    res = play_all(env, eps, policies)
    reference = "shortest" if with_baselines else "agent"
    summary, ratios = compare(res, reference)
    typer.echo(markdown({"replay": summary}, {"replay": ratios}, reference))
    if out is not None:
        write_json_atomic(
            out,
            {
                "summary": summary,
                "ratios": ratios,
                "results": {k: as_rows(v) for k, v in res.items()},
            },
        )
        typer.echo(f"wrote {out}")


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
    follower: Annotated[
        str, typer.Option(help="agent | shortest | costmap | replan | replan_oracle")
    ] = "agent",
    seconds: Annotated[int, typer.Option(min=1, help="Seconds shown at most.")] = 120,
    policy: PolicyOpt = Path("models/rl/policy.pt"),
    data: DataOpt = Path("data"),
    models: ModelsOpt = Path("models"),
    seed: Annotated[int, typer.Option(help="Seed of what is drawn at random.")] = 0,
) -> None:
    """GIF of one episode: the robot, the workers' heatmap and the forecast layer."""
    import json

    import numpy as np

    from heatfleet.config import compose, validate
    from heatfleet.rl.agent import load_policy, replay_env
    from heatfleet.rl.baselines import baselines
    from heatfleet.rl.evaluate import model_policy
    from heatfleet.rl.figures import render_episode
    from heatfleet.rl.scenario import Episode, sample_episodes

    model, env_cfg = load_policy(policy)
    env = replay_env(data, models, [run], env_cfg, evaluated=False)
    ep = sample_episodes(
        np.random.default_rng(seed),
        env.runs,
        env.pairs,
        1,
        env.episode_frames,
        None,
        env.history_s,
    )[0]
    lay = env.layouts[env.runs[0].layout_id]
    for name, value in (("--start", start), ("--goal", goal)):
        if value is not None and value not in lay.access:
            raise InputError(
                name,
                f"no station {value!r} in layout {lay.key!r} "
                f"(stations: {', '.join(sorted(lay.access))})",
            )
    ep = Episode(0, ep.t0 if t0 is None else t0, start or ep.start, goal or ep.goal)
    policies = {"agent": model_policy(model), **baselines(validate(compose()).rl.baselines)}
    if follower not in policies:
        raise InputError("--follower", f"one of {', '.join(policies)}, got {follower!r}")
    info = render_episode(
        env, ep, policies[follower], out, seconds, title=f"{follower}: {ep.start} -> {ep.goal}"
    )
    keys = ("is_success", "occupied_s", "exposure", "path_m")
    typer.echo(json.dumps({k: info.get(k) for k in keys}))
    typer.echo(f"wrote {out}")
