"""Pictures of the path follower: learning curves (like STAR Figure 36), the policies side by
side, and an animated episode with the robot, the workers' heatmap and the forecast."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from PIL import Image

from heatfleet.rl.curriculum import CurriculumLog
from heatfleet.rl.env import PathFollowEnv
from heatfleet.rl.evaluate import Policy
from heatfleet.rl.scenario import Episode
from heatfleet.viz import draw_heatmap, grab, save_figure, save_gif


def _rolling(values: Sequence[float], n: int) -> np.ndarray:
    v = np.asarray(values, dtype=np.float64)
    if len(v) == 0:
        return v
    c = np.cumsum(np.insert(v, 0, 0.0))
    k = np.minimum(np.arange(1, len(v) + 1), n)
    return (c[1:] - c[np.arange(1, len(v) + 1) - k]) / k


def plot_learning_curves(log: CurriculumLog, out: str | Path, window: int = 50) -> None:
    """Training return, success (training episodes and validation) and exposure over
    environment steps, with the curriculum's stage changes marked."""
    fig, axes = plt.subplots(3, 1, figsize=(8, 8.5), sharex=True)
    steps = [e["step"] for e in log.episodes]
    for ax, key, label in zip(
        axes,
        ("return", "success", "exposure"),
        ("episode return", "success rate", "exposure (worker-s)"),
        strict=True,
    ):
        vals = [e[key] for e in log.episodes]
        ax.plot(steps, vals, ".", ms=2, alpha=0.25, color="tab:blue")
        ax.plot(
            steps, _rolling(vals, window), color="tab:blue", label=f"training (mean of {window})"
        )
        ax.set_ylabel(label)
        for st in log.stages[1:]:
            ax.axvline(st["step"], color="0.4", ls="--", lw=0.8)
    ev = log.evaluations
    axes[1].plot(
        [e["step"] for e in ev],
        [e["success"] for e in ev],
        "o-",
        color="tab:orange",
        label="validation (greedy)",
    )
    for k, st in enumerate(log.stages):  # staggered: early stages can be close together
        axes[0].annotate(f"{st['workers']} workers", (st["step"], 1.0),
                         xycoords=("data", "axes fraction"), xytext=(3, -12 - 11 * k),
                         textcoords="offset points", fontsize=8)  # fmt: skip
    axes[1].legend(loc="lower right", fontsize=8)
    axes[0].legend(loc="lower right", fontsize=8)
    axes[-1].set_xlabel("environment steps (s of robot time)")
    fig.suptitle("Double DQN path follower: learning curves over the curriculum")
    save_figure(fig, out)


def plot_policies(
    summary: Mapping[str, Mapping[str, Mapping[str, float]]], out: str | Path
) -> None:
    """Bars of time to goal, exposure and success per policy, one group of bars per evaluation
    group."""
    groups = list(summary)
    names = list(next(iter(summary.values())))
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    width = 0.8 / len(names)
    for ax, key, label in zip(
        axes,
        ("time_s", "exposure", "success"),
        ("time to goal (s)", "exposure (worker-s)", "success rate"),
        strict=True,
    ):
        for k, name in enumerate(names):
            vals = [summary[g][name][key] for g in groups]
            ax.bar(np.arange(len(groups)) + k * width, vals, width, label=name)
        ax.set_xticks(np.arange(len(groups)) + 0.4 - width / 2, groups, fontsize=8)
        ax.set_ylabel(label)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, out)


def render_episode(
    env: PathFollowEnv,
    episode: Episode,
    policy: Policy,
    out: str | Path,
    seconds: int,
    title: str = "",
    fps: float = 5.0,
) -> dict[str, Any]:
    """Play ``policy`` on ``episode`` and write a GIF of its first ``seconds`` seconds: workers'
    counts (heatmap), the forecast layer of the farthest horizon (blue where the belief is at
    least 0.1), the robot's trail and the goal. Returns the episode's totals."""
    obs, _ = env.reset(options={"episode": episode})
    frames: list[tuple[int, float, float, np.ndarray | None]] = []
    info: dict[str, Any] = {}
    for _ in range(seconds):
        belief = None
        if env.beliefs is not None:
            belief = env.beliefs.at(episode.run, env.t)[-1].reshape(env.layout.grid.shape)
        frames.append((env.t, env.x, env.y, belief))
        obs, _, term, trunc, info = env.drive(policy(env, obs))
        if term or trunc:
            frames.append((env.t, env.x, env.y, None))
            break
    lay, g = env.layout, env.layout.grid
    xs = [f[1] for f in frames] + [env.goal[0]]
    ys = [f[2] for f in frames] + [env.goal[1]]
    pad = 12.0
    box = (
        max(min(xs) - pad, g.x0),
        min(max(xs) + pad, g.x1),
        max(min(ys) - pad, g.y0),
        min(max(ys) + pad, g.y1),
    )
    images: list[Image.Image] = []
    fig, ax = plt.subplots(figsize=(6, 6))
    for k, (t, x, y, belief) in enumerate(frames):
        ax.clear()
        draw_heatmap(ax, env.run.frames[t].astype(np.float64), g, lay.objects, 2.0, None)
        if belief is not None:
            shown = np.ma.masked_where(belief < 0.1, belief)
            ax.imshow(shown, extent=g.extent, origin="lower", cmap="Blues", vmin=0, vmax=1,
                      alpha=0.6)  # fmt: skip
        ax.plot(xs[: k + 1], ys[: k + 1], "-", color="tab:green", lw=1.5)
        ax.plot([x], [y], "o", color="tab:green", ms=7, mec="k")
        ax.plot([env.goal[0]], [env.goal[1]], "*", color="gold", ms=14, mec="k")
        ax.set_xlim(box[0], box[1])
        ax.set_ylim(box[2], box[3])
        ax.set_title(f"{title}  t = {t - episode.t0} s  (blue: forecast)".strip(), fontsize=9)
        images.append(grab(fig))
    plt.close(fig)
    save_gif(images, out, fps)
    return info
