"""Training the path follower: Double DQN over vectorised environments with the curriculum,
SB3's training records forwarded to MLflow, and the saved policy logged as an MLflow model."""

from __future__ import annotations

import contextlib
import math
import numbers
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.logger import KVWriter, Logger
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from heatfleet.config import RLConfig, RLEnvConfig, RLTrainConfig
from heatfleet.rl.agent import load_policy
from heatfleet.rl.beliefs import Beliefs
from heatfleet.rl.curriculum import CurriculumCallback, CurriculumLog, validation_evaluator
from heatfleet.rl.dqn import DoubleDQN
from heatfleet.rl.env import PathFollowEnv, observation_space
from heatfleet.rl.features import MapExtractor
from heatfleet.rl.replay import DictNStepReplayBuffer, DictPrioritizedReplayBuffer
from heatfleet.rl.scenario import PlanningLayout, RunFrames, sample_episodes
from heatfleet.tracking import log_pyfunc_model, requirements

MONITOR_KEYS = ("is_success", "exposure", "occupied_s")
"""Episode-end info the Monitor wrapper keeps (the learning curves read them)."""


@dataclass(frozen=True)
class RunPool:
    """Recorded runs to play episodes on, with their forecast layers (None: no layers)."""

    runs: Sequence[RunFrames]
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
    """A Double DQN with the map CNN, its hyperparameters from ``rl.train`` (``n_steps > 1``:
    sampling n-step returns, :class:`heatfleet.rl.replay.DictNStepReplayBuffer`; ``per_alpha >
    0``: by priority, :class:`~heatfleet.rl.replay.DictPrioritizedReplayBuffer`)."""
    replay: dict[str, Any] = {}
    nstep = {"n_steps": t.n_steps, "gamma": t.gamma}
    if t.per_alpha > 0:
        replay = {
            "replay_buffer_class": DictPrioritizedReplayBuffer,
            "replay_buffer_kwargs": {**nstep, "alpha": t.per_alpha, "beta": t.per_beta},
        }
    elif t.n_steps > 1:
        replay = {"replay_buffer_class": DictNStepReplayBuffer, "replay_buffer_kwargs": nstep}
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
        **replay,
    )


def train_agent(
    layouts: dict[str, PlanningLayout],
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
    test runs and held-out layouts are never touched here. ``log_metrics(metrics, step)``
    receives the curriculum's evaluations and SB3's records (:class:`MetricsWriter`).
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
    writers: list[KVWriter] = [MetricsWriter(log_metrics)] if log_metrics is not None else []
    model.set_logger(Logger(folder=None, output_formats=writers))
    with torch_threads(cfg.train.threads):
        model.learn(cfg.train.timesteps, callback=callback, progress_bar=True)
    return model, callback.log


class MetricsWriter(KVWriter):
    """An SB3 logger output that forwards every dump's finite numbers (``rollout/ep_rew_mean``,
    ``train/loss``, ``rollout/exploration_rate`` …) with the dump's step to
    ``log_metrics(metrics, step)`` (the training's MLflow run). Keys recorded with
    ``exclude="mlflow"`` are left out; strings, figures and videos are never numbers."""

    def __init__(self, log_metrics: Callable[[dict[str, float], int], None]) -> None:
        self.log_metrics = log_metrics

    def write(
        self, key_values: dict[str, Any], key_excluded: dict[str, tuple[str, ...]], step: int = 0
    ) -> None:
        """Forward the numbers of one dump."""
        metrics = {
            key: float(value)
            for key, value in key_values.items()
            if isinstance(value, numbers.Real)
            and math.isfinite(value)
            and "mlflow" not in (key_excluded.get(key) or ())
        }
        if metrics:
            self.log_metrics(metrics, step)

    def close(self) -> None:
        """Nothing to release."""


def log_policy_model(run_id: str, policy: Path, env_cfg: RLEnvConfig) -> str:
    """Log a saved policy (``models/rl/policy.pt``) to its training run as an MLflow pyfunc
    model: ``predict`` takes a batch of observations of ``env_cfg``'s environment (a dict of
    float32 arrays, ``map [B, layers, window, window]`` and ``scalars [B, n]``) and gives the
    greedy actions ``[B]`` (int64: a heading index, ``N_HEADINGS`` to stop). Returns its URI."""
    from mlflow.models import ModelSignature
    from mlflow.types import ColSpec, Schema, TensorSpec

    inputs: list[ColSpec | TensorSpec] = []
    for key, box in observation_space(env_cfg).items():
        assert box.shape is not None  # Box spaces
        inputs.append(TensorSpec(np.dtype(np.float32), (-1, *box.shape), key))
    signature = ModelSignature(
        inputs=Schema(inputs),
        outputs=Schema([TensorSpec(np.dtype(np.int64), (-1,))]),
    )
    reqs = requirements("heatfleet", "mlflow", "torch", "stable-baselines3", "gymnasium")
    return log_pyfunc_model(run_id, __name__, policy, signature, reqs)


class PolicyPredictor:
    """A saved policy's greedy actions on observation batches (what MLflow's pyfunc calls)."""

    def __init__(self, path: str | Path) -> None:
        self.policy, self.env_cfg = load_policy(path)

    def predict(self, model_input: dict[str, np.ndarray]) -> np.ndarray:
        """The greedy action of each observation of the batch."""
        actions, _ = self.policy.predict(model_input, deterministic=True)
        return np.asarray(actions, dtype=np.int64)


def _load_pyfunc(data_path: str) -> PolicyPredictor:
    """MLflow's loader of :func:`log_policy_model`'s models."""
    return PolicyPredictor(data_path)
