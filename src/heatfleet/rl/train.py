"""Training the path follower: Double DQN over vectorised environments with the curriculum."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence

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
    runs: Sequence[Run],
    pairs: dict[str, list[tuple[str, str]]],
    cfg: RLConfig,
    seed: int,
    beliefs: Beliefs | None,
    log_metrics: Callable[[dict[str, float], int], None] | None = None,
) -> tuple[DoubleDQN, CurriculumLog]:
    """Train on ``runs`` (every curriculum stage's worker count among them) with the curriculum.

    Validation episodes for promotion are drawn from the same training runs (other starts and
    station pairs, fixed by ``seed``); held-out layouts and runs are never touched here.
    """

    def make() -> Monitor:
        return Monitor(
            PathFollowEnv(layouts, runs, pairs, cfg.env, beliefs), info_keywords=MONITOR_KEYS
        )

    venv = DummyVecEnv([make for _ in range(cfg.train.n_envs)])
    val_env = PathFollowEnv(layouts, runs, pairs, cfg.env, beliefs)
    rng = np.random.default_rng([seed, 7])
    val_episodes = {
        w: sample_episodes(
            rng,
            runs,
            pairs,
            cfg.curriculum.eval_episodes,
            val_env.episode_frames,
            [k for k, r in enumerate(runs) if r.n_workers == w],
            val_env.history_s,
        )
        for w in cfg.curriculum.workers
    }
    callback = CurriculumCallback(
        cfg.curriculum.workers,
        validation_evaluator(val_env, val_episodes),
        cfg.curriculum.threshold,
        cfg.curriculum.eval_every,
        cfg.curriculum.max_stage_steps,
        log_metrics,
    )
    model = build_model(venv, cfg.train, seed)
    with torch_threads(cfg.train.threads):
        model.learn(cfg.train.timesteps, callback=callback, progress_bar=True)
    return model, callback.log
