"""Cost maps: levels, inflation, station groups; the costmap stage on synthetic heatmaps."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from heatfleet.config import compose
from heatfleet.errors import ConfigError
from heatfleet.grid import GridSpec, count_disks
from heatfleet.heatmap.frame import HeatmapMeta
from heatfleet.heatmap.parquet import HeatmapWriter
from heatfleet.planning.costmap import cost_levels, cost_map, group_fields, station_groups
from heatfleet.planning.fields import PlanningError
from heatfleet.planning.paths import extract_path
from heatfleet.tasks.runner import execute
from tests.conftest import REPO


def test_levels_follow_the_thresholds() -> None:
    occ = np.array([[0.0, 0.009, 0.01, 0.2, 0.99]])
    assert cost_levels(occ, [0.01, 0.03, 0.06, 0.12]).tolist() == [[0, 0, 1, 4, 4]]
    with pytest.raises(PlanningError, match="increasing"):
        cost_levels(occ, [0.1, 0.05])
    with pytest.raises(PlanningError, match="NaN"):
        cost_levels(np.array([[np.nan]]), [0.1])


def test_cost_map_inflates_obstacles_by_the_robot() -> None:
    g = GridSpec(0, 0, 0.5, 10, 10)
    obstacles = np.zeros(g.shape, dtype=bool)
    obstacles[5, 5] = True
    occ = np.zeros(g.shape)
    occ[0, 0] = 0.5
    cost = cost_map(g, occ, obstacles, [0.1], [1.0, 5.0], robot_radius_m=0.3)
    assert cost[0, 0] == 5.0 and cost[9, 9] == 1.0
    assert np.isinf(cost[5, 5]) and np.isinf(cost[5, 4])  # a neighbour's centre is 0.25 m off
    assert np.isfinite(cost[4, 4])  # the diagonal one is 0.354 m off the obstacle's corner
    assert np.isfinite(cost[5, 3])  # 0.75 m off
    wider = cost_map(g, occ, obstacles, [0.1], [1.0, 5.0], robot_radius_m=0.36)
    assert np.isinf(wider[4, 4])
    with pytest.raises(PlanningError, match="needs 2 values"):
        cost_map(g, occ, obstacles, [0.1], [1.0])


def test_station_groups_and_batch_fields() -> None:
    stations = [
        {"name": "WS1A", "kind": "station", "station_type": 1, "access": [1.5, 1.5]},
        {"name": "WS1B", "kind": "station", "station_type": 1, "access": [8.5, 8.5]},
        {"name": "coffee1", "kind": "coffee", "station_type": 0, "access": [5.5, 1.5]},
    ]
    groups = station_groups(stations)
    assert list(groups) == ["station1", "coffee"]
    g = GridSpec(0, 0, 1.0, 10, 10)
    cost = np.ones(g.shape)
    fields = group_fields(g, cost, groups)
    assert fields.shape == (2, 11, 11)
    # the group's field is the nearer of its two stations
    assert fields[0, 8, 8] < 1.0 and fields[0, 2, 2] < 1.0 and fields[0, 1, 9] > 5


def test_costmap_config_is_checked() -> None:
    with pytest.raises(ConfigError, match="one value more than costmap.thresholds"):
        compose(["costmap.level_costs=[1.0,2.0]"], REPO)
    with pytest.raises(ConfigError, match="costmap.thresholds must increase"):
        compose(["costmap.thresholds=[0.1,0.05,0.2,0.3]"], REPO)


@pytest.mark.integration
def test_stage_on_synthetic_heatmaps_bends_paths_around_the_crowd(
    external: Path, tmp_path: Path, monkeypatch
) -> None:  # type: ignore[no-untyped-def]
    """Crowd recorded with the heatmap core across the STAR factory's middle aisle: the
    costmap stage must price it and the path from the entrance to WS5B must go around."""
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    params = compose(["profile=tiny", "layout.count=0", "split.test_layouts=[]"], REPO)
    params["paths"].update(
        external=str((REPO / "data/external").resolve()),
        data=str(tmp_path / "data"),
        reports=str(tmp_path / "reports"),
        models=str(tmp_path / "models"),
    )
    params["tracking"]["uri"] = f"sqlite:///{tmp_path / 'mlflow.db'}"
    for stage in ("samples", "layouts", "sim_configs"):
        execute(stage, params, REPO)
    grid = GridSpec.from_dict(
        json.loads((tmp_path / "data/layouts/star_factory/grid.json").read_text())
    )
    rng = np.random.default_rng(0)
    # 30 workers milling in the open floor around (-10..10, -5..3), for 200 s
    meta = HeatmapMeta(grid, "synthetic0", "star_factory", duration_s=200, n_workers=30, seed=0)
    run = tmp_path / "data/heatmaps/sim/star_factory/synthetic0/heatmaps.parquet"  # a training run
    with HeatmapWriter(run, meta) as w:
        for t in range(200):
            x = rng.uniform(-12, 12, 30)
            y = rng.uniform(-8, 3, 30)
            w.write(t, count_disks(grid, x, y, 0.3))
    avg = execute("average", params, REPO)
    assert avg["detail"]["by_layout"]["star_factory"]["runs"] == 1
    cm = execute("costmaps", params, REPO)
    assert cm["detail"]["by_layout"]["star_factory"]["runs"] == 1
    assert cm["detail"]["by_layout"]["star_factory"]["mean_cost"] > 1.0
    out = tmp_path / "data/costmaps/star_factory"
    cost = np.load(out / "cost.npy")
    groups = json.loads((out / "groups.json").read_text())
    fields = np.load(out / "fields.npy").astype(np.float64)
    k = groups["groups"].index("station5")
    path = extract_path(
        fields[k],
        cost,
        grid,
        (-45.0, -20.0),
        goals=[tuple(p) for p in groups["access"]["station5"]],
    )
    # the crowd sits in x -12..12, y -8..3: the path goes below it
    crossing = (np.abs(path.points[:, 0]) < 8) & (path.points[:, 1] > -6) & (path.points[:, 1] < 1)
    assert not crossing.any()
    assert (tmp_path / "reports/costmaps/figures/star_factory_levels.png").stat().st_size > 10_000


def test_obstacle_cost_without_workers(tmp_path: Path) -> None:
    from heatfleet.errors import InputError
    from heatfleet.planning.costmap import obstacle_cost, read_multipliers

    grid = GridSpec(0.0, 0.0, 1.0, 5, 4)
    walls = np.zeros(grid.shape, dtype=bool)
    walls[:, 0] = True
    cost = obstacle_cost(grid, walls)
    assert np.isinf(cost[:, 0]).all() and (cost[:, 1:] == 1).all()
    assert np.isinf(obstacle_cost(grid, walls, 0.6)[:, 1]).all()  # grown by the robot
    np.save(tmp_path / "m.npy", np.full(grid.shape, 2.0))
    doubled = obstacle_cost(grid, walls, multipliers=read_multipliers(tmp_path / "m.npy", (4, 5)))
    assert (doubled[:, 1:] == 2).all() and np.isinf(doubled[:, 0]).all()
    with pytest.raises(InputError, match=r"m.npy: cost grid has shape \(4, 5\), the layout's"):
        read_multipliers(tmp_path / "m.npy", (5, 4))
    (tmp_path / "bad.npy").write_text("no array")
    with pytest.raises(InputError, match="bad.npy: not a readable .npy cost grid"):
        read_multipliers(tmp_path / "bad.npy", (4, 5))


def test_worker_cost_is_scipys_convolution_with_the_ring_bit_for_bit() -> None:
    """Against ``scipy.ndimage.convolve`` (the peer), on whole counts (heatmaps) and on
    expected ones (beliefs, where the order of the sums shows)."""
    from scipy.ndimage import convolve

    from heatfleet.planning.costmap import worker_cost

    ring = np.array([[0.5, 0.5, 0.5], [0.5, 1.0, 0.5], [0.5, 0.5, 0.5]])
    rng = np.random.default_rng(0)
    for k in range(60):
        shape = (int(rng.integers(1, 30)), int(rng.integers(1, 30)))
        counts = (
            ((rng.random(shape) < 0.3) * rng.integers(1, 9, shape)).astype(np.uint8)
            if k % 2
            else (rng.random(shape) ** 3 * rng.random()).astype(
                (np.float32, np.float64)[k % 4 // 2]
            )
        )
        c = float(rng.choice([20.0, 7.3, 1e-3]))
        want = c * convolve(counts.astype(np.float64), ring, mode="constant")
        assert np.array_equal(worker_cost(counts, c), want)
    one = worker_cost(np.pad(np.ones((1, 1), np.uint8), 2), 10.0)
    assert one[2, 2] == 10.0 and one[1, 1] == 5.0 and one[0, 0] == 0.0


def test_worker_cost_at_prices_each_cell_in_its_own_layer() -> None:
    """Each cell's value is :func:`worker_cost` of the layer it picks (the spread from the
    neighbours read in that layer too); bad picks are named."""
    from heatfleet.planning.costmap import worker_cost, worker_cost_at
    from heatfleet.planning.fields import PlanningError

    rng = np.random.default_rng(1)
    layers = (rng.random((4, 9, 7)) < 0.2) * rng.random((4, 9, 7)).astype(np.float32)
    pick = rng.integers(0, 4, (9, 7))
    got = worker_cost_at(layers, pick, 20.0)
    whole = np.stack([worker_cost(layer, 20.0) for layer in layers])
    assert np.array_equal(got, np.take_along_axis(whole, pick[None], axis=0)[0])
    with pytest.raises(PlanningError, match="outside 0..3"):
        worker_cost_at(layers, pick + 1, 20.0)
    with pytest.raises(PlanningError, match="shape"):
        worker_cost_at(layers, pick[:-1], 20.0)
