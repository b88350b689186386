"""The crowd simulation on the STAR factory: validity, behaviour, determinism, bad input."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from heatfleet.errors import ConfigError, LayoutFormatError
from heatfleet.heatmap.parquet import HeatmapFile
from heatfleet.layout.objects_xml import FactoryLayout, read_objects_xml
from heatfleet.sim.params import SimParams
from heatfleet.sim.profiles import parse_profiles
from heatfleet.sim.recorders import Recorders, UsageRecorder
from heatfleet.sim.run import Recording, RunSpec, simulate_run
from heatfleet.sim.simulation import Simulation
from heatfleet.sim.world import build_world
from tests.conftest import EXTERNAL, REPO

STAR_XML = EXTERNAL / "layouts/seed_factory_objects.xml"
PROFILES = yaml.safe_load((REPO / "conf/workers/star.yaml").read_text())


@pytest.fixture(scope="module")
def star_world():  # type: ignore[no-untyped-def]
    return build_world(read_objects_xml(STAR_XML, layout_id="star_factory"))


@pytest.fixture(scope="module")
def hundred(star_world):  # type: ignore[no-untyped-def]
    """100 workers for 15 simulated minutes."""
    sim = Simulation(star_world, parse_profiles(PROFILES), 100, 0)
    usage = UsageRecorder()
    stats = sim.run(900, Recorders(usage))
    return sim, stats, usage


def test_world_of_the_star_factory(star_world) -> None:  # type: ignore[no-untyped-def]
    assert len(star_world.targets) == 23 and len(star_world.coffees) == 3
    assert [len(star_world.of_type(k)) for k in range(1, 9)] == [2, 3, 2, 3, 3, 2, 2, 3]
    # the gate stands outside the top wall: the navigation grid covers it
    assert star_world.nav.y1 > 55.79 and star_world.gate.pos[1] > 55
    # walking from the gate to WS5A goes round through the 10 m gap at the top left
    k = next(i for i, t in enumerate(star_world.targets) if t.name == "WS5A")
    d = star_world.path_distance(k, star_world.gate.pos[0], star_world.gate.pos[1] - 0.3)
    assert d > 150  # ~86 m to the gap along the outside, then down to y = -18
    assert all(len(t.slots) >= 4 for t in star_world.targets)


def test_world_fields_are_the_same_on_threads(star_world) -> None:  # type: ignore[no-untyped-def]
    threaded = build_world(star_world.layout, threads=2)
    assert np.array_equal(threaded.fields, star_world.fields)
    assert np.array_equal(threaded.directions.dirs, star_world.directions.dirs)


def test_hundred_workers_are_valid(hundred) -> None:  # type: ignore[no-untyped-def]
    sim, stats, _ = hundred
    s = stats.summary(sim.world)
    assert s["wall_penetrations"] == 0 and s["max_wall_depth_m"] == 0.0
    assert s["overlap_p99_m"] < 0.06 and s["overlap_max_m"] < 0.2  # of a 0.6 m body
    assert sim.active.all()  # everyone came in through the gate
    assert s["cycles_mean"] > 0.5
    assert 1.0 < s["speed_p50"] < 1.5


def test_workers_follow_their_process(hundred) -> None:  # type: ignore[no-untyped-def]
    sim, _, usage = hundred
    names = {t.name: t for t in sim.world.targets}
    by_worker: dict[int, list[str]] = {}
    for w, station, arrive, start, end in usage.rows:
        assert arrive <= start <= end
        by_worker.setdefault(w, []).append(station)
        tgt = names[station]
        if tgt.kind == "station":
            dur = end - start
            mean = 10 if tgt.station_type in (3, 6) else 30
            assert 1 <= dur <= mean * 3
    for w, visits in by_worker.items():
        cycle = sim.profiles.profiles[sim.kind[w]].cycle
        types = [names[v].station_type for v in visits if names[v].kind == "station"]
        expected = [cycle[i % len(cycle)] for i in range(len(types))]
        assert types == expected, (w, sim.kind[w], types)
    queued = [(w, s) for w, s, arrive, start, end in usage.rows if start - arrive > 5]
    assert queued  # with 100 workers someone queues


def test_one_worker_takes_the_nearest_station(star_world) -> None:  # type: ignore[no-untyped-def]
    prof = dict(PROFILES, coffee_probability=0.0, profiles={"solo": {"share": 1.0, "cycle": [4]}})
    sim = Simulation(star_world, parse_profiles(prof), 1, 3)
    usage = UsageRecorder()
    sim.run(400, Recorders(usage))
    first = usage.rows[0][1]
    gate = star_world.gate.pos
    dists = {
        star_world.targets[k].name: star_world.path_distance(k, gate[0], gate[1] - 0.3)
        for k in star_world.of_type(4)
    }
    assert first == min(dists, key=dists.get)


def test_runs_are_byte_identical(star_world, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from heatfleet.grid import count_disks

    grid = star_world.layout.heatmap_grid(1.0, (-50.0, -50.0, 50.0, 50.0))
    prof = parse_profiles(PROFILES)
    digests = []
    for k in range(2):
        run = tmp_path / f"copy{k}" / "r0"  # the folder name is the run id in the metadata
        simulate_run(RunSpec(star_world, prof, 40, 7, 300), Recording(run, grid, trajectories=True))
        digests.append(
            {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(run.iterdir())}
        )
    assert digests[0] == digests[1] and len(digests[0]) == 4  # temporary.parquet too
    first = tmp_path / "copy0" / "r0"
    other = simulate_run(
        RunSpec(star_world, prof, 40, 8, 300), Recording(tmp_path / "other" / "r0", grid)
    )
    assert other["seed"] == 8
    assert (tmp_path / "other/r0/heatmaps.parquet").read_bytes() != (
        first / "heatmaps.parquet"
    ).read_bytes()
    hf = HeatmapFile(first / "heatmaps.parquet")
    assert hf.meta.grid == grid and hf.meta.n_workers == 40 and hf.meta.duration_s == 300
    traj = pq.read_table(first / "trajectories.parquet")
    assert traj.column_names == ["t", "worker", "x", "y", "state"]
    at = traj.filter(traj.column("t").to_numpy() == 250)
    x = at.column("x").to_numpy().astype(np.float64)
    y = at.column("y").to_numpy().astype(np.float64)
    expected = count_disks(grid, x, y, 0.3)  # from float32 positions: a rim may flip a cell
    assert np.abs(hf.to_dense(250, 251)[0].astype(int) - expected).sum() <= 2
    assert expected.sum() > 0


def test_bad_input_is_refused_before_the_run(star_world, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    no_gate = FactoryLayout(
        tuple(o for o in star_world.layout.objects if o.kind != "gate"), "nogate"
    )
    with pytest.raises(LayoutFormatError, match="nogate: layout has no gate"):
        build_world(no_gate)
    no_type8 = FactoryLayout(
        tuple(o for o in star_world.layout.objects if o.station_type != 8), "no8"
    )
    with pytest.raises(ConfigError, match=r"no8 has no working station of type\(s\) \[8\]"):
        Simulation(build_world(no_type8), parse_profiles(PROFILES), 10, 0)
    bad = dict(
        PROFILES, profiles={"a": {"share": 0.6, "cycle": [1]}, "b": {"share": 0.6, "cycle": [2]}}
    )
    with pytest.raises(ConfigError, match="shares must sum to 1, got 1.2"):
        parse_profiles(bad)
    bad = dict(PROFILES, work_time={**PROFILES["work_time"], "type3": {"mean": -10}})
    with pytest.raises(ConfigError, match=r"work_time.type3.mean"):
        parse_profiles(bad)
    with pytest.raises(ConfigError, match="n_workers must be > 0"):
        Simulation(star_world, parse_profiles(PROFILES), 0, 0)
    # walls ORCA heeds must lie within the wall hash's reach (8.3 m: 2 s at 2 m/s, r, a cell)
    far = SimParams(time_horizon_obst=3.0)  # 3 s x 1.5 x 1.8 m/s + 0.3 m = 8.4 m
    with pytest.raises(ConfigError, match=r"time_horizon_obst 3 s .* 8\.40 m .* 8\.30 m"):
        Simulation(star_world, parse_profiles(PROFILES), 10, 0, far)
    Simulation(star_world, parse_profiles(PROFILES), 10, 0, SimParams(time_horizon_obst=2.9))
    assert not list(tmp_path.iterdir())
