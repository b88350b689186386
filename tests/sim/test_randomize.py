"""Behaviour varied per run (``sim.randomize``, ``sim.out_of_range``): off changes nothing; on,
every run draws values within its ranges, the same for the same run in any call or process;
out-of-range runs lie outside; bad ranges are one-line errors naming the key; the metadata and
the stage's metrics record what was drawn; a short simulation runs and differs."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

from heatfleet.config import HeatfleetConfig, compose, compose_under, validate
from heatfleet.errors import ConfigError
from heatfleet.heatmap.frame import HeatmapMeta
from heatfleet.heatmap.parquet import OBJECTS_FILE, HeatmapFile
from heatfleet.layout.objects_xml import read_objects_xml
from heatfleet.sim import run as sim_run
from heatfleet.sim.params import SimParams
from heatfleet.sim.profiles import WorkerProfiles, parse_profiles
from heatfleet.sim.randomize import (
    PARAM_QUANTITIES,
    Behaviour,
    BehaviourRanges,
    OutOfRangeRanges,
    coverage,
    draw,
)
from heatfleet.sim.run import Recording, RunSpec, simulate_run
from heatfleet.sim.world import World, build_world
from heatfleet.tasks import simulate as stage
from heatfleet.workspace import Workspace
from tests.conftest import EXTERNAL, REPO, random_run

PROFILES = parse_profiles(yaml.safe_load((REPO / "conf/workers/star.yaml").read_text()))
QUANTITIES = list(BehaviourRanges.model_fields)
OFF = ["sim.randomize=null", "sim.out_of_range=null"]
"""Every test starts from the simulator without randomisation and adds what it turns on."""
ON = [*OFF, "sim.randomize={}"]
OUT = [*ON, "sim.out_of_range={layouts: [star_factory], worker_counts: [20, 40], seeds: [7, 8]}"]
RUNS = [
    (layout, n, seed)
    for layout in ("star_factory", "wfc_000")
    for n in (30, 100)
    for seed in range(12)
]


def _within(value: Any, span: list[Any]) -> bool:
    """Whether ``value`` lies in ``span`` (closed), or is one of its processes."""
    return value in span if isinstance(span[0], str) else span[0] <= value <= span[1]


def test_the_three_models_name_the_same_quantities() -> None:
    assert QUANTITIES == list(OutOfRangeRanges.model_fields)
    assert ["drawn_from", *QUANTITIES] == list(Behaviour.model_fields)


def test_on_in_every_profile_with_the_documented_ranges_and_null_turns_it_off() -> None:
    conf = yaml.safe_load((REPO / "conf/sim/default.yaml").read_text())
    assert BehaviourRanges.model_validate(conf["randomize"]) == BehaviourRanges()
    for profile in ("tiny", "small", "full"):
        sim = validate(compose([f"profile={profile}"])).sim
        assert sim.randomize == BehaviourRanges() and sim.out_of_range is not None
        assert sim.out_of_range.ranges == OutOfRangeRanges()
        off = validate(compose([f"profile={profile}", *OFF])).sim
        assert off.randomize is None and off.out_of_range is None


@pytest.fixture
def staged(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Any:
    """The ``simulate`` stage on the tiny profile with ``overrides``, its runs not simulated:
    the jobs it makes and the metrics it returns."""
    seen: dict[str, Any] = {}

    def run_jobs(jobs: list[stage.SimJob], s: Any, desc: str) -> list[dict[str, Any]]:
        seen["jobs"] = jobs
        return [_result(job) for job in jobs]

    monkeypatch.setattr(stage, "run_jobs", run_jobs)
    monkeypatch.setattr(stage, "_pictures", lambda *args: None)

    def run(overrides: list[str]) -> tuple[HeatfleetConfig, list[stage.SimJob], dict[str, Any]]:
        cfg = validate(compose_under(["profile=tiny", *OFF, *overrides], REPO, tmp_path))
        for layout in ("star_factory", "wfc_000"):
            folder = Path(cfg.paths.data) / "layouts" / layout
            folder.mkdir(parents=True, exist_ok=True)
            (folder / OBJECTS_FILE).write_bytes(b"objects")
        metrics = stage.run_simulate(cfg, tmp_path)
        return cfg, seen["jobs"], metrics

    return run


def _result(job: stage.SimJob) -> dict[str, Any]:
    """What :func:`simulate_run` returns of a job, its validity figures made up."""
    figures = dict.fromkeys(
        ("wall_penetrations", "overlap_p99_m", "overlap_max_m", "stuck_events"), 0
    )
    drawn = {} if job.behaviour is None else {"behaviour": job.behaviour.record()}
    return {
        "run_id": Path(job.out).name,
        "layout": Path(job.out).parent.name,
        "n_workers": job.n,
        "seed": job.seed,
        **drawn,
        **figures,
        "cycles_mean": 1.0,
        "temporary_obstacles": 0,
    }


def test_off_the_stage_makes_todays_jobs_and_metrics(staged: Any) -> None:
    cfg, jobs, metrics = staged([])
    ws = Workspace.of(cfg, Path())
    out = Path(jobs[0].out).parents[1]
    expected = [
        stage.sim_job(ws, layout, n, seed, cfg.sim.duration_s, out, SimParams())
        for layout in cfg.sim.layouts
        for n in cfg.sim.worker_counts
        for seed in cfg.sim.seeds
    ]
    assert [j._replace(trajectories=False) for j in jobs] == expected
    assert [j.trajectories for j in jobs] == [True, False, False] * 2  # the first of each layout
    assert all(j.behaviour is None and j.params == SimParams() for j in jobs)
    assert set(metrics) == {"runs", "all", "detail"} and metrics["runs"] == len(expected)


def test_off_a_run_simulates_the_profiles_and_parameters_as_they_are(
    star_world: World, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    seen: list[tuple[WorkerProfiles, SimParams | None]] = []

    class Seen(sim_run.Simulation):
        def __init__(
            self, world: World, profiles: WorkerProfiles, n: int, seed: int, params: SimParams
        ) -> None:
            seen.append((profiles, params))
            super().__init__(world, profiles, n, seed, params)

    monkeypatch.setattr(sim_run, "Simulation", Seen)
    params = SimParams(time_horizon=2.5)
    spec = RunSpec(star_world, PROFILES, 10, 0, 5, params)
    result = simulate_run(spec, Recording(tmp_path / "r", _grid(star_world)))
    assert seen[0][0] is PROFILES and seen[0][1] is params
    assert "behaviour" not in result
    meta = HeatmapFile(tmp_path / "r/heatmaps.parquet").meta
    assert dict(meta.source) == {"simulator": "heatfleet.sim", "dt": 0.2}
    assert Behaviour.from_source(meta.source) is None


def test_on_every_value_lies_within_its_range_and_runs_differ() -> None:
    ranges = BehaviourRanges()
    spans = ranges.spans()
    assert set(spans) == set(QUANTITIES)
    drawn = [draw(ranges, *run) for run in RUNS]
    for b in drawn:
        assert b.drawn_from == "randomize"
        for name, span in spans.items():
            assert _within(getattr(b, name), span), (name, getattr(b, name), span)
    distinct = {name: len({getattr(b, name) for b in drawn}) for name in QUANTITIES}
    assert distinct == {
        **dict.fromkeys(QUANTITIES, len(RUNS)),  # a real of its own for every run
        "arrival_process": 2,
        "max_neighbors": 5,  # 6 to 10
    }
    speeds = [b.speed_scale for b in drawn if b.speed_scale is not None]
    assert min(speeds) < 0.9 and max(speeds) > 1.1  # the runs spread over the range


def test_a_null_range_keeps_todays_value_and_leaves_the_others_draws_alone() -> None:
    full, narrowed = BehaviourRanges(), BehaviourRanges(speed_scale=None, time_horizon=[1.0, 1.2])
    for run in RUNS[:5]:
        a, b = draw(full, *run), draw(narrowed, *run)
        assert b.speed_scale is None
        assert 1.0 <= (b.time_horizon or 0) <= 1.2
        same = [k for k in QUANTITIES if k not in ("speed_scale", "time_horizon")]
        assert [getattr(a, k) for k in same] == [getattr(b, k) for k in same]
        profiles, params = b.apply(PROFILES, SimParams())
        assert profiles.speed == PROFILES.speed and params.time_horizon == b.time_horizon


def test_a_runs_draw_is_the_same_in_any_call_order_and_process() -> None:
    ranges = BehaviourRanges()
    first = [draw(ranges, *run).record() for run in RUNS]
    assert [draw(ranges, *run).record() for run in reversed(RUNS)] == first[::-1]
    code = (
        "import json; from heatfleet.sim.randomize import BehaviourRanges, draw; "
        f"print(json.dumps([draw(BehaviourRanges(), *r).record() for r in {RUNS[:6]!r}]))"
    )
    env = {**os.environ, "PYTHONHASHSEED": "123"}  # str hashes differ from this process's
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env
    )
    assert json.loads(out.stdout) == first[:6]
    assert draw(ranges, "star_factory", 30, 0) != draw(ranges, "star_factory", 30, 1)
    assert draw(ranges, "star_factory", 30, 0) != draw(ranges, "star_factory", 100, 0)
    assert draw(ranges, "star_factory", 30, 0) != draw(ranges, "wfc_000", 30, 0)


def test_out_of_range_values_lie_outside_the_training_ranges() -> None:
    sim = validate(compose(OUT)).sim
    assert sim.randomize is not None and sim.out_of_range is not None
    train, shifted = sim.randomize.spans(), sim.out_of_range.ranges.spans()
    assert set(shifted) == set(QUANTITIES) - {"arrival_process"}
    for run in RUNS:
        b = draw(sim.randomize, *run, sim.out_of_range.ranges)
        assert b.drawn_from == "out_of_range"
        for name, span in shifted.items():
            value = getattr(b, name)
            assert _within(value, span) and not _within(value, train[name]), (name, value)
        assert b.arrival_process in train["arrival_process"]  # null: drawn from training


def test_the_stage_draws_every_run_and_adds_the_out_of_range_runs(staged: Any) -> None:
    cfg, jobs, metrics = staged([*OUT, "sim.layouts=[wfc_000]"])
    trained = [j for j in jobs if j.seed in cfg.sim.seeds]
    shifted = [j for j in jobs if j.seed not in cfg.sim.seeds]
    assert len(trained) == 3 and len(shifted) == 4  # wfc_000 x 30 workers x 3 seeds; 2 x 2
    s = cfg.sim
    assert s.randomize is not None and s.out_of_range is not None
    for job in jobs:
        layout = Path(job.out).parent.name
        ranges = s.out_of_range.ranges if job in shifted else None
        assert job.behaviour == draw(s.randomize, layout, job.n, job.seed, ranges)
        assert job.behaviour.drawn_from == ("out_of_range" if job in shifted else "randomize")
    assert {Path(j.out).parent.name for j in shifted} == {"star_factory"}
    assert not any(j.trajectories for j in shifted)
    sim_dir = Workspace.of(cfg, Path()).sim_heatmaps  # the out-of-range layout's folder too
    assert (sim_dir / "star_factory" / OBJECTS_FILE).read_bytes() == b"objects"
    cover = metrics["behaviour"]
    assert cover["randomize"]["runs"] == 3 and cover["out_of_range"]["runs"] == 4
    speeds = [j.behaviour.speed_scale for j in shifted if j.behaviour is not None]
    assert cover["out_of_range"]["speed_scale"] == {"min": min(speeds), "max": max(speeds)}
    by_run = metrics["detail"]["by_run"]
    assert all("behaviour" in r for r in by_run.values())


def test_out_of_range_seeds_must_have_no_role(staged: Any) -> None:
    bad = [*ON, "sim.out_of_range={worker_counts: [20], seeds: [2, 9]}"]
    with pytest.raises(ConfigError, match=r"^sim.out_of_range.seeds \[2\] have a role in split"):
        staged(bad)


def test_coverage_lists_the_least_and_greatest_value_and_the_processes() -> None:
    a = Behaviour(drawn_from="randomize", speed_scale=0.9, arrival_process="uniform")
    b = Behaviour(drawn_from="randomize", speed_scale=1.1, arrival_process="uniform")
    c = Behaviour(drawn_from="out_of_range", speed_scale=0.7, max_neighbors=12)
    assert coverage([a, b, c]) == {
        "out_of_range": {
            "runs": 1,
            "speed_scale": {"min": 0.7, "max": 0.7},
            "max_neighbors": {"min": 12, "max": 12},
        },
        "randomize": {
            "runs": 2,
            "speed_scale": {"min": 0.9, "max": 1.1},
            "arrival_process": {"uniform": 2},
        },
    }


SHIFT = "sim.out_of_range={{worker_counts: [20], seeds: [9], ranges: {{{}}}}}"
"""An out-of-range override whose ranges are the text given."""


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["sim.randomize={speed_scale: [1.2, 0.8]}"], "sim.randomize.speed_scale: must be [min, "),
        (["sim.randomize={work_time_scale: [1.0, 1.0]}"], "sim.randomize.work_time_scale: must"),
        (["sim.randomize={coffee_time_scale: []}"], "sim.randomize.coffee_time_scale must have"),
        (["sim.randomize={arrival_process: []}"], "sim.randomize.arrival_process must have at"),
        (["sim.randomize={coffee_probability: [0.1, 1.5]}"], "coffee_probability[1] must be <="),
        (["sim.randomize={speed_scale: [-0.5, 1.0]}"], "sim.randomize.speed_scale[0] must be > "),
        (["sim.randomize={max_neighbors: [4, 40]}"], "sim.randomize.max_neighbors[1] must be <="),
        (["sim.randomize={arrival_window_s: [-10, 60]}"], "sim.randomize.arrival_window_s[0] m"),
        (["sim.randomize={walk: [1, 2]}"], "sim.randomize.walk is not a known key"),
        (
            [*ON, SHIFT.format("speed_scale: [0.8, 0.9]")],
            "out_of_range.ranges.speed_scale [0.8, 0.9] must lie outside its training range",
        ),
        (
            [*ON, SHIFT.format("time_horizon: [3.0, 4.0]")],  # touches [1.5, 3.0]: 3 s inside
            "out_of_range.ranges.time_horizon [3.0, 4.0] must lie outside",
        ),
        (
            [*ON, SHIFT.format("arrival_process: [poisson]")],
            "out_of_range.ranges.arrival_process ['poisson'] must lie outside",
        ),
        (
            ["sim.randomize={speed_scale: null}", SHIFT.format("speed_scale: [0.5, 0.6]")],
            "out_of_range.ranges.speed_scale needs a training range",
        ),
        ([SHIFT.format("speed_scale: [0.5, 0.6]")], "sim: out_of_range needs randomize"),
        ([*ON, "sim.out_of_range={worker_counts: [20]}"], "sim.out_of_range.seeds is required"),
        ([*ON, SHIFT.format("speed_scale: [3, 4]")], "out_of_range.ranges.speed_scale[0] must"),
    ],
)
def test_bad_ranges_are_one_line_errors_naming_the_key(overrides: list[str], message: str) -> None:
    with pytest.raises(ConfigError) as err:
        validate(compose([*OFF, *overrides]))
    assert message in str(err.value) and "\n" not in str(err.value)


def test_a_behaviour_applies_its_values_and_nothing_else() -> None:
    b = draw(BehaviourRanges(), "star_factory", 100, 0)
    profiles, params = b.apply(PROFILES, SimParams())
    s, p = b.speed_scale or 0, PROFILES
    assert profiles.speed.mean == pytest.approx(p.speed.mean * s)
    assert profiles.speed.max == pytest.approx(p.speed.max * s)
    t1, t3 = profiles.work(1), profiles.work(3)
    w = b.work_time_scale or 0
    assert (t1.mean, t1.sd, t1.min) == pytest.approx((30 * w, 6 * w, p.work(1).min))
    assert t3.mean == pytest.approx(10 * w)
    assert profiles.coffee_time.mean == pytest.approx(20 * (b.coffee_time_scale or 0))
    assert profiles.coffee_probability == b.coffee_probability
    assert (profiles.arrival.window_s, profiles.arrival.process) == (
        b.arrival_window_s,
        b.arrival_process,
    )
    assert (profiles.profiles, profiles.radius_m) == (p.profiles, p.radius_m)
    assert set(PARAM_QUANTITIES) == set(QUANTITIES) & set(SimParams.model_fields)
    changed = {k: getattr(params, k) for k in PARAM_QUANTITIES}
    assert changed == {k: getattr(b, k) for k in PARAM_QUANTITIES}
    untouched = set(SimParams.model_fields) - set(changed)
    assert {k: getattr(params, k) for k in untouched} == {
        k: getattr(SimParams(), k) for k in untouched
    }
    assert Behaviour(drawn_from="randomize").apply(PROFILES, SimParams()) == (p, SimParams())


def test_the_recorded_behaviour_round_trips(tmp_path: Path) -> None:
    b = draw(BehaviourRanges(), "star_factory", 100, 0, OutOfRangeRanges())
    source = json.loads(json.dumps({"simulator": "heatfleet.sim", "behaviour": b.record()}))
    assert Behaviour.from_source(source) == b
    meta, _ = random_run()
    with_b = dataclasses.replace(meta, source=source)
    back = HeatmapMeta.from_dict(json.loads(json.dumps(with_b.to_dict())))
    assert Behaviour.from_source(back.source) == b
    assert Behaviour.from_source(HeatmapMeta.from_dict(meta.to_dict()).source) is None


@pytest.fixture(scope="module")
def star_world() -> World:
    """The STAR factory's world."""
    xml = EXTERNAL / "layouts/seed_factory_objects.xml"
    return build_world(read_objects_xml(xml, layout_id="star_factory"))


def _grid(world: World) -> Any:
    return world.layout.heatmap_grid(1.0, (-50.0, -50.0, 50.0, 50.0))


def test_a_short_simulation_with_randomisation_runs_and_differs(
    star_world: World, tmp_path: Path
) -> None:
    grid = _grid(star_world)
    b = draw(BehaviourRanges(), "star_factory", 20, 0)
    off = simulate_run(RunSpec(star_world, PROFILES, 20, 0, 60), Recording(tmp_path / "off", grid))
    on = simulate_run(
        RunSpec(star_world, PROFILES, 20, 0, 60, behaviour=b), Recording(tmp_path / "on", grid)
    )
    assert on["behaviour"] == b.record() and "behaviour" not in off
    assert on["wall_penetrations"] == 0 and on["speed_p90"] > 0
    meta = HeatmapFile(tmp_path / "on/heatmaps.parquet").meta
    assert Behaviour.from_source(meta.source) == b
    assert (tmp_path / "on/heatmaps.parquet").read_bytes() != (
        tmp_path / "off/heatmaps.parquet"
    ).read_bytes()
