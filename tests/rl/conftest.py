"""Synthetic layouts and runs for the RL tests (no pipeline data needed)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from heatfleet.config import RLEnvConfig, compose, validate
from heatfleet.grid import GridSpec
from heatfleet.rl.scenario import PlanningLayout, RunFrames


def open_layout(
    nx: int = 30, ny: int = 20, walls: list[tuple[int, int]] | None = None, key: str = "toy"
) -> PlanningLayout:
    """A hall of ``nx × ny`` 1-m cells with a border wall, ``walls`` (cells) blocked, and two
    stations: ``W`` at the west end and ``E`` at the east end of the middle row."""
    grid = GridSpec(0.0, 0.0, 1.0, nx, ny)
    blocked = np.zeros((ny, nx), dtype=bool)
    blocked[[0, -1], :] = True
    blocked[:, [0, -1]] = True
    for i, j in walls or []:
        blocked[j, i] = True
    cost = np.where(blocked, np.inf, 1.0)
    mid = ny // 2 + 0.5
    return PlanningLayout(key, grid, blocked, cost, {"W": (2.5, mid), "E": (nx - 2.5, mid)})


def still_run(
    layout: PlanningLayout, n_frames: int, workers: list[tuple[int, int]], n: int = 1
) -> RunFrames:
    """A run where ``n`` workers stand still in each of the ``workers`` cells."""
    frames = np.zeros((n_frames, *layout.grid.shape), dtype=np.uint8)
    for i, j in workers:
        frames[:, j, i] = n
    return RunFrames(f"{layout.key}/still", layout.key, len(workers) * n, 0, frames)


def env_config(**overrides: object) -> RLEnvConfig:
    """The default ``rl.env`` with short episodes and no history layers, so an episode may
    start at second 0 (``overrides`` as ``key=value``)."""
    cfg = validate(compose()).rl.env
    return cfg.model_copy(update={"max_episode_s": 80, "history_s": 0, **overrides})


def write_planning_folders(data: Path, lay: PlanningLayout, planned: list[str]) -> None:
    """``lay`` as the pipeline leaves it under ``data``: its layout folder (grid, stations
    typed 1, 2, … by name) and cost-map folder (cost map, the planning runs ``planned``)."""
    layout, costs = data / "layouts" / lay.key, data / "costmaps" / lay.key
    layout.mkdir(parents=True)
    costs.mkdir(parents=True)
    (layout / "grid.json").write_text(json.dumps(lay.grid.to_dict()))
    stations = [
        {"name": n, "kind": "station", "station_type": k, "access": list(p)}
        for k, (n, p) in enumerate(sorted(lay.access.items()), start=1)
    ]
    (layout / "stations.json").write_text(json.dumps(stations))
    np.save(costs / "cost.npy", lay.cost)
    (costs / "runs.json").write_text(json.dumps({"runs": planned}))
