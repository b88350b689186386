"""Worlds kept on disk: the same world back, a miss for other inputs, a bad entry rebuilt, and
the command-line run byte for byte as without the cache."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from heatfleet.cli import app
from heatfleet.layout.objects_xml import read_objects_xml
from heatfleet.sim.world import build_world
from heatfleet.sim.world_cache import cached_world, world_key
from tests.conftest import EXTERNAL

STAR_XML = EXTERNAL / "layouts/seed_factory_objects.xml"


def test_a_cached_world_is_the_built_one(tmp_path: Path) -> None:
    layout = read_objects_xml(STAR_XML, layout_id="star_factory")
    built = build_world(layout)
    first = cached_world(layout, folder=tmp_path)
    (entry,) = tmp_path.glob("*.pkl")
    stamp = entry.stat().st_mtime_ns
    again = cached_world(layout, folder=tmp_path)
    assert entry.stat().st_mtime_ns == stamp  # read, not rebuilt
    for w in (first, again):
        assert np.array_equal(w.fields, built.fields)
        assert np.array_equal(w.directions.dirs, built.directions.dirs)
        assert w.targets == built.targets
    assert world_key(layout, 0.3, 0.5, 2.0) != world_key(layout, 0.25, 0.5, 2.0)
    entry.write_bytes(b"not a pickle")
    assert np.array_equal(cached_world(layout, folder=tmp_path).fields, built.fields)
    key, world = pickle.loads(entry.read_bytes())  # the bad entry was replaced
    assert key == world_key(layout, 0.3, 0.5, 2.0) and np.array_equal(world.fields, built.fields)


def test_simulate_writes_the_same_run_with_and_without_the_cache(tmp_path: Path) -> None:
    runner = CliRunner()
    base = ["simulate", str(STAR_XML), "--duration", "30", "--n-workers", "20"]
    outs = []
    for k, flag in enumerate(("--no-world-cache", "--world-cache", "--world-cache")):
        out = tmp_path / str(k) / "run"  # the folder's name is the run's id
        res = runner.invoke(app, [*base, "--out", str(out), flag])
        assert res.exit_code == 0, res.output
        outs.append((out / "heatmaps.parquet").read_bytes())
    assert outs[0] == outs[1] == outs[2]
