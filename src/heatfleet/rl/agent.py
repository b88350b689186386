"""A saved path follower and the replay setup around it (for ``heatfleet rl evaluate|render``)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from heatfleet.config import RLEnvConfig
from heatfleet.errors import InputError
from heatfleet.forecast.data import RunInfo
from heatfleet.heatmap.parquet import HeatmapFile
from heatfleet.rl.beliefs import make_beliefs
from heatfleet.rl.dqn import DoubleDQN
from heatfleet.rl.env import PathFollowEnv
from heatfleet.rl.scenario import Layout, Run, load_layout, load_run, station_pairs

SPEC = "spec.json"
"""Written beside ``policy.zip``: the environment the policy was trained in."""


def load_policy(path: str | Path) -> tuple[DoubleDQN, RLEnvConfig]:
    """A trained policy (``models/rl/policy.zip``) and its environment config.

    Raises:
        InputError: naming the file when the policy or its ``spec.json`` is missing.
    """
    path = Path(path)
    spec = path.with_name(SPEC)
    for p in (path, spec):
        if not p.is_file():
            raise InputError(p, "missing (train one with `dvc repro rl`)")
    env_cfg = RLEnvConfig.model_validate(json.loads(spec.read_text())["env"])
    return DoubleDQN.load(path, device="cpu"), env_cfg


def replay_env(
    data_dir: Path, models_dir: Path, run_paths: Sequence[Path], env_cfg: RLEnvConfig
) -> PathFollowEnv:
    """An environment replaying ``run_paths`` (``heatmaps.parquet`` files) on the layouts and
    cost maps under ``data_dir``, with the forecast layers ``env_cfg`` asks for (a learned
    forecaster from ``models_dir/forecaster``).

    Raises:
        InputError: naming the run when its layout has no cost map here.
    """
    layouts: dict[str, Layout] = {}
    runs: list[Run] = []
    for path in run_paths:
        meta = HeatmapFile(path).meta
        if meta.layout_id not in layouts:
            if not (data_dir / "costmaps" / meta.layout_id).is_dir():
                raise InputError(path, f"layout {meta.layout_id!r} has no cost map in {data_dir}")
            layouts[meta.layout_id] = load_layout(
                data_dir / "layouts", data_dir / "costmaps", meta.layout_id
            )
        info = RunInfo(Path(path), meta.layout_id, meta.n_workers, meta.seed)
        runs.append(load_run(info, layouts[meta.layout_id]))
    pairs = {
        k: station_pairs(lay, env_cfg.min_path_m, env_cfg.max_path_m) for k, lay in layouts.items()
    }
    beliefs = make_beliefs(env_cfg, runs, layouts, models_dir / "forecaster")
    return PathFollowEnv(layouts, runs, pairs, env_cfg, beliefs)
