"""A saved path follower and the replay setup around it (for ``heatfleet rl evaluate|render``)."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.dqn.policies import MultiInputPolicy
from torch import Tensor

from heatfleet.config import RLConfig, RLEnvConfig, RLTrainConfig
from heatfleet.errors import InputError
from heatfleet.followers import AGENT
from heatfleet.heatmap.parquet import HeatmapFile
from heatfleet.heatmap.runs import RecordedRun
from heatfleet.io import read_torch_weights, write_json_atomic, write_torch_atomic
from heatfleet.rl.baselines import baselines
from heatfleet.rl.beliefs import LearnedBeliefs, make_beliefs
from heatfleet.rl.dqn import DoubleDQN
from heatfleet.rl.env import PathFollowEnv, observation_space
from heatfleet.rl.evaluate import Policy, model_policy
from heatfleet.rl.features import MapExtractor
from heatfleet.rl.scenario import (
    Episode,
    PlanningLayout,
    RunFrames,
    check_unplanned,
    load_layout,
    load_run,
    sample_episodes,
    station_pairs,
)
from heatfleet.workspace import Workspace

logger = logging.getLogger(__name__)

POLICY_FORMAT = "heatfleet-rl-policy/1"
SPEC = "spec.json"
"""Written beside the policy: what it was trained on, readable (the policy file holds it too)."""


def save_policy(path: str | Path, model: DoubleDQN, spec: dict[str, Any]) -> None:
    """Write the trained Q-network and ``spec`` (``env``: the ``rl.env`` it was trained in,
    ``train``: ``rl.train``, and whatever else describes it) as a plain ``torch`` dict, plus
    ``spec.json`` beside it; byte-identical for the same training. (SB3's ``save`` zip carries
    wall-clock times and object addresses, so it is not used.)"""
    write_torch_atomic(path, {"format": POLICY_FORMAT, "spec": spec, "q_net": q_net_state(model)})
    write_json_atomic(Path(path).with_name(SPEC), spec)


def q_net_state(model: DoubleDQN) -> dict[str, Tensor]:
    """The trained Q-network's weights, on the CPU (what :func:`build_policy` takes)."""
    return {k: v.detach().cpu() for k, v in model.policy.q_net.state_dict().items()}


def build_policy(
    env_cfg: RLEnvConfig, train: RLTrainConfig, q_net: dict[str, Tensor]
) -> MultiInputPolicy:
    """SB3's DQN ``MultiInputPolicy`` for ``env_cfg``'s observations with the network of
    ``train`` and the weights ``q_net`` (online and target alike), in evaluation mode."""
    policy = MultiInputPolicy(
        observation_space(env_cfg),
        spaces.Discrete(env_cfg.actions + 1),
        lambda _: 0.0,
        net_arch=list(train.net_arch),
        features_extractor_class=MapExtractor,
        features_extractor_kwargs={"features_dim": train.features_dim, "channels": train.channels},
    )
    policy.q_net.load_state_dict(q_net)
    policy.q_net_target.load_state_dict(q_net)
    policy.set_training_mode(False)
    return policy


def load_policy(path: str | Path) -> tuple[MultiInputPolicy, RLEnvConfig]:
    """A trained policy (``models/rl/policy.pt``; loaded ``weights_only``) rebuilt as SB3's DQN
    ``MultiInputPolicy``, and the environment config it was trained in.

    Raises:
        InputError: naming the file when it is missing or not a heatfleet policy.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "missing (train one with `dvc repro rl`)")
    payload = read_torch_weights(path, "a heatfleet RL policy")
    if not isinstance(payload, dict) or payload.get("format") != POLICY_FORMAT:
        raise InputError(path, f"not a heatfleet RL policy (expected format {POLICY_FORMAT})")
    spec = payload["spec"]
    env_cfg = RLEnvConfig.model_validate(spec["env"])
    train = RLTrainConfig.model_validate(spec["train"])
    return build_policy(env_cfg, train, payload["q_net"]), env_cfg


def replay_env(
    ws: Workspace, run_paths: Sequence[Path], env_cfg: RLEnvConfig, evaluated: bool
) -> PathFollowEnv:
    """An environment replaying ``run_paths`` (``heatmaps.parquet`` files) on the layouts and
    cost maps of ``ws``, with the forecast layers ``env_cfg`` asks for (a learned forecaster
    from its ``models/forecaster``). ``evaluated``: the runs are played to measure, so none
    may be one its layout's cost map was built from.

    Raises:
        InputError: naming the run when its layout has no cost map here, or when it is
            evaluated but built that cost map.
    """
    layouts: dict[str, PlanningLayout] = {}
    runs: list[RunFrames] = []
    infos: list[RecordedRun] = []
    for path in run_paths:
        meta = HeatmapFile(path).meta
        if meta.layout_id not in layouts:
            if not ws.costmap(meta.layout_id).is_dir():
                raise InputError(path, f"layout {meta.layout_id!r} has no cost map in {ws.data}")
            layouts[meta.layout_id] = load_layout(ws.layouts, ws.costmaps, meta.layout_id)
        infos.append(RecordedRun.read(path))
        runs.append(load_run(infos[-1], layouts[meta.layout_id]))
    if evaluated:
        check_unplanned(infos, layouts)
    pairs = {
        k: station_pairs(lay, env_cfg.min_path_m, env_cfg.max_path_m) for k, lay in layouts.items()
    }
    beliefs = make_beliefs(env_cfg, runs, layouts, ws.forecaster_models)
    return PathFollowEnv(layouts, runs, pairs, env_cfg, beliefs)


def replay_policies(
    model: MultiInputPolicy, env: PathFollowEnv, ws: Workspace, rl: RLConfig | None = None
) -> dict[str, Policy]:
    """The agent (:data:`~heatfleet.followers.AGENT`) and, given ``rl``, the planning baselines
    (a)–(e), (e) on the live beliefs of ``ws``'s forecaster ``rl.env.forecaster`` over the runs
    ``env`` replays (left out, with a warning, when there is no such checkpoint)."""
    policies: dict[str, Policy] = {AGENT: model_policy(model)}
    if rl is None:
        return policies
    checkpoint = ws.forecaster_models / f"{rl.env.forecaster}.pt"
    learned = None
    if checkpoint.is_file():
        learned = LearnedBeliefs(env.runs, env.layouts, checkpoint, rl.beliefs.horizons)
    else:
        logger.warning("replanner (e) left out: no forecaster checkpoint %s", checkpoint)
    return {**policies, **baselines(rl.baselines, learned)}


def replay_episodes(env: PathFollowEnv, n: int, seed: int) -> list[Episode]:
    """``n`` episodes of the runs ``env`` replays (round robin), drawn with ``seed``."""
    rng = np.random.default_rng(seed)
    return sample_episodes(rng, env.runs, env.pairs, n, env.episode_frames, None, env.history_s)


def chosen_episode(
    env: PathFollowEnv,
    seed: int,
    start: str | None = None,
    goal: str | None = None,
    t0: int | None = None,
) -> Episode:
    """An episode of the first run ``env`` replays: from station ``start`` to ``goal`` from
    second ``t0``, each drawn with ``seed`` where not given.

    Raises:
        InputError: naming ``--start`` or ``--goal`` when the layout has no such station.
    """
    ep = replay_episodes(env, 1, seed)[0]
    lay = env.layouts[env.runs[0].layout_id]
    for name, value in (("--start", start), ("--goal", goal)):
        if value is not None and value not in lay.access:
            raise InputError(
                name,
                f"no station {value!r} in layout {lay.key!r} "
                f"(stations: {', '.join(sorted(lay.access))})",
            )
    return Episode(0, ep.t0 if t0 is None else t0, start or ep.start, goal or ep.goal)
