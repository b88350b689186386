"""The curriculum over worker counts (STAR step 10c) as an SB3 callback.

Training starts on runs with the first stage's worker count. Every ``eval_every`` environment
steps the greedy policy plays fixed validation episodes of the current stage; when its success
rate reaches ``threshold`` the training environments move on to the next stage's runs. A stage
that has not passed after ``max_stage_steps`` is promoted anyway, and the record says so
(``reason: budget``), so a run always ends on the hardest stage and a reader sees how it got
there. Finished training episodes are recorded for the learning curves; every evaluation logs
the validation summary, the training episodes' means since the last one and SB3's training
statistics (loss, exploration rate) to MLflow.

DQN's greedy policy can collapse for a while between two good evaluations, so the weights kept
at the end are those of the best evaluation on the last stage (highest success rate, then
lowest exposure), as SB3's ``EvalCallback`` keeps a best model; ``CurriculumLog.best`` says
which evaluation that was.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from heatfleet.rl.evaluate import EpisodeResult, play_batched, summarise


@dataclass
class CurriculumLog:
    """What happened: training episodes, evaluations and stage changes (for curves and MLflow)."""

    episodes: list[dict[str, float]] = field(default_factory=list)
    evaluations: list[dict[str, float]] = field(default_factory=list)
    stages: list[dict[str, Any]] = field(default_factory=list)
    best: dict[str, float] | None = None


class CurriculumCallback(BaseCallback):
    """Promote the training environments through ``stages`` (worker counts).

    Args:
        stages: worker counts in order.
        evaluate: ``evaluate(workers, model) -> results`` plays the model's greedy policy on
            the validation episodes of that stage (see :func:`validation_evaluator`).
        threshold: success rate that promotes.
        eval_every: environment steps between evaluations.
        max_stage_steps: environment steps after which a stage is promoted regardless.
        log_metrics: ``log_metrics(metrics, step)`` (MLflow), called on every evaluation and
            every stage change.
    """

    def __init__(
        self,
        stages: Sequence[int],
        evaluate: Callable[[int, Any], list[EpisodeResult]],
        threshold: float,
        eval_every: int,
        max_stage_steps: int,
        log_metrics: Callable[[dict[str, float], int], None] | None = None,
    ) -> None:
        super().__init__()
        self.stages = list(stages)
        self.evaluate = evaluate
        self.threshold, self.eval_every, self.max_stage_steps = (
            threshold,
            eval_every,
            max_stage_steps,
        )
        self.log_metrics = log_metrics or (lambda m, s: None)
        self.stage = 0
        self.stage_start = 0
        self.next_eval = eval_every
        self.log = CurriculumLog()
        self._best_weights: dict[str, Any] | None = None

    @property
    def workers(self) -> int:
        """The current stage's worker count."""
        return self.stages[self.stage]

    def _on_training_start(self) -> None:
        self.training_env.env_method("set_workers", self.workers)
        self._record_stage("start", float("nan"))

    def _record_stage(self, reason: str, success: float) -> None:
        row = {
            "step": self.num_timesteps,
            "stage": self.stage,
            "workers": self.workers,
            "reason": reason,
            "success": success,
        }
        self.log.stages.append(row)
        self.log_metrics(
            {"curriculum/stage": self.stage, "curriculum/workers": self.workers}, self.num_timesteps
        )

    def _on_step(self) -> bool:
        for info in self.locals.get("infos", []):
            ep = info.get("episode")
            if ep is not None:
                self.log.episodes.append(
                    {
                        "step": self.num_timesteps,
                        "return": float(ep["r"]),
                        "length": int(ep["l"]),
                        "success": float(info.get("is_success", False)),
                        "exposure": float(info.get("exposure", 0)),
                        "workers": self.workers,
                    }
                )
        if self.num_timesteps >= self.next_eval:
            self.next_eval += self.eval_every
            self._evaluate()
        return True

    def _evaluate(self) -> None:
        results = self.evaluate(self.workers, self.model)
        s = summarise(results)
        row = {"step": self.num_timesteps, "workers": self.workers, **s}
        self.log.evaluations.append(row)
        recent = [e for e in self.log.episodes if e["step"] > self.num_timesteps - self.eval_every]
        keys = ("return", "success", "exposure", "length") if recent else ()
        train = {f"train/{k}": float(np.mean([e[k] for e in recent])) for k in keys}
        evals = {f"eval/{k}": v for k, v in s.items() if np.isfinite(v)}
        self.log_metrics({**evals, **train}, self.num_timesteps)  # SB3's own: its logger
        if self.stage + 1 >= len(self.stages):
            self._keep_if_best(row)
            return
        passed = s["success"] >= self.threshold
        if passed or self.num_timesteps - self.stage_start >= self.max_stage_steps:
            self.stage += 1
            self.stage_start = self.num_timesteps
            self.training_env.env_method("set_workers", self.workers)
            self._record_stage("passed" if passed else "budget", s["success"])

    def _keep_if_best(self, row: dict[str, float]) -> None:
        best = self.log.best
        if best is None or (row["success"], -row["exposure"]) > (
            best["success"],
            -best["exposure"],
        ):
            self.log.best = row
            self._best_weights = copy.deepcopy(self.model.policy.state_dict())

    def _on_training_end(self) -> None:
        if self._best_weights is not None:
            self.model.policy.load_state_dict(self._best_weights)


def validation_evaluator(
    make_env: Callable[[], Any], episodes_by_workers: dict[int, list[Any]]
) -> Callable[[int, Any], list[EpisodeResult]]:
    """An ``evaluate`` for :class:`CurriculumCallback` over fixed episodes per worker count,
    played together (:func:`heatfleet.rl.evaluate.play_batched`) in environments from
    ``make_env``, made once."""
    most = max((len(v) for v in episodes_by_workers.values()), default=0)
    envs = [make_env() for _ in range(most)]

    def evaluate(workers: int, model: Any) -> list[EpisodeResult]:
        episodes = episodes_by_workers[workers]
        return play_batched(envs[: len(episodes)], episodes, model)

    return evaluate
