"""Training the path follower: Double DQN over vectorised environments with the curriculum."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np
import torch
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from heatfleet.config import RLConfig, RLTrainConfig
from heatfleet.rl.beliefs import Beliefs
from heatfleet.rl.curriculum import CurriculumCallback, CurriculumLog, validation_evaluator
from heatfleet.rl.dqn import DoubleDQN
from heatfleet.rl.env import PathFollowEnv
from heatfleet.rl.features import MapExtractor
from heatfleet.rl.scenario import Layout, Run, sample_episodes

MONITOR_KEYS = ("is_success", "exposure", "occupied_s")
"""Episode-end info the Monitor wrapper keeps (the learning curves read them)."""


@dataclass(frozen=True)
class RunPool:
    """Recorded runs to play episodes on, with their forecast layers (None: no layers)."""

    runs: Sequence[Run]
    beliefs: Beliefs | None


@contextlib.contextmanager
def torch_threads(n: int) -> Iterator[None]:
    """Run the block with ``n`` torch threads and restore the previous count after (a stage
    must not change the process's torch settings for the stages after it)."""
    previous = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


def build_model(env: VecEnv, t: RLTrainConfig, seed: int) -> DoubleDQN:
    """A Double DQN with the map CNN, its hyperparameters from ``rl.train``."""
    return DoubleDQN(
        "MultiInputPolicy",
        env,
        learning_rate=t.learning_rate,
        buffer_size=t.buffer_size,
        learning_starts=t.learning_starts,
        batch_size=t.batch_size,
        gamma=t.gamma,
        train_freq=t.train_freq,
        gradient_steps=t.gradient_steps,
        target_update_interval=t.target_update_interval,
        exploration_fraction=t.exploration_fraction,
        exploration_final_eps=t.exploration_final_eps,
        policy_kwargs={
            "features_extractor_class": MapExtractor,
            "features_extractor_kwargs": {"features_dim": t.features_dim, "channels": t.channels},
            "net_arch": list(t.net_arch),
        },
        seed=seed,
        device=t.device,
        verbose=0,
    )


def train_agent(
    layouts: dict[str, Layout],
    train: RunPool,
    val: RunPool,
    pairs: dict[str, list[tuple[str, str]]],
    cfg: RLConfig,
    seed: int,
    log_metrics: Callable[[dict[str, float], int], None] | None = None,
) -> tuple[DoubleDQN, CurriculumLog]:
    """Train on ``train`` with the curriculum; promote and keep the best weights on ``val``.

    Both pools must hold runs of every curriculum stage's worker count. Validation episodes
    (fixed by ``seed``) are played on the validation runs only (the split's ``val`` seeds);
    test runs and held-out layouts are never touched here.
    """

    def make() -> Monitor:
        return Monitor(
            PathFollowEnv(layouts, train.runs, pairs, cfg.env, train.beliefs),
            info_keywords=MONITOR_KEYS,
        )

    venv = DummyVecEnv([make for _ in range(cfg.train.n_envs)])

    def make_val() -> PathFollowEnv:
        return PathFollowEnv(layouts, val.runs, pairs, cfg.env, val.beliefs)

    val_env = make_val()
    rng = np.random.default_rng([seed, 7])
    val_episodes = {
        w: sample_episodes(
            rng,
            val.runs,
            pairs,
            cfg.curriculum.eval_episodes,
            val_env.episode_frames,
            [k for k, r in enumerate(val.runs) if r.n_workers == w],
            val_env.history_s,
        )
        for w in cfg.curriculum.workers
    }
    callback = CurriculumCallback(
        cfg.curriculum.workers,
        validation_evaluator(make_val, val_episodes),
        cfg.curriculum.threshold,
        cfg.curriculum.eval_every,
        cfg.curriculum.max_stage_steps,
        log_metrics,
    )
    model = build_model(venv, cfg.train, seed)
    with torch_threads(cfg.train.threads):
        model.learn(cfg.train.timesteps, callback=callback, progress_bar=True)
    return model, callback.log
