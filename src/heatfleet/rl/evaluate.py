"""Playing policies on fixed episodes and summarising what they did."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from tqdm import tqdm

from heatfleet.followers import POLICY_LABELS, REFERENCE
from heatfleet.rl.env import PathFollowEnv
from heatfleet.rl.scenario import Episode

Policy = Callable[[PathFollowEnv, dict | None], int | None]
"""A policy: (environment, observation) → absolute heading (0..35), or None to stop
(:meth:`PathFollowEnv.drive`). A policy that does not read the observation (an ``observes``
attribute that is False, see :func:`observes`) is given None."""

TIME_RATIO = "time_vs_shortest"
"""The key of a policy's paired time ratio to the reference policy (:func:`compare`)."""


@dataclass(frozen=True)
class EpisodeResult:
    """What one policy did in one episode (times and distances of successful episodes are
    what the table averages)."""

    success: bool
    time_s: int
    path_m: float
    occupied_s: int
    exposure: int
    min_clearance_m: float
    shortest_m: float
    detour_s: int = 0
    """Seconds a temporary object stood in the way (:class:`PathFollowEnv`'s totals)."""


def observes(policy: Policy) -> bool:
    """Whether ``policy`` reads its observation (a field follower does not: it is given None,
    and the environment steps without building one, :meth:`PathFollowEnv.advance`)."""
    return bool(getattr(policy, "observes", True))


def play(env: PathFollowEnv, episode: Episode, policy: Policy) -> EpisodeResult:
    """Play ``policy`` on ``episode`` to its end."""
    obs: dict | None
    obs, info0 = env.reset(options={"episode": episode})
    if not observes(policy):
        obs = None
    while True:
        if obs is None:
            terminated, truncated, info = env.advance(policy(env, None))
        else:
            obs, _, terminated, truncated, info = env.drive(policy(env, obs))
        if terminated or truncated:
            return _result(env, info0, info, terminated)


def play_batched(
    envs: Sequence[PathFollowEnv], episodes: Sequence[Episode], model: Any
) -> list[EpisodeResult]:
    """A model's greedy policy on ``episodes``, each in its own environment of ``envs`` (one
    per episode), all stepped together so that each second costs one batched forward of the
    network (``model.predict`` on stacked observations) instead of one per episode. Gives
    what :func:`play` with :func:`model_policy` gives, episode by episode."""
    if len(envs) != len(episodes):
        raise ValueError(f"{len(envs)} environments for {len(episodes)} episodes")
    started = [env.reset(options={"episode": ep}) for env, ep in zip(envs, episodes, strict=True)]
    obs = [o for o, _ in started]
    out: list[EpisodeResult | None] = [None] * len(envs)
    active = list(range(len(envs)))
    while active:
        batch = {k: np.stack([obs[i][k] for i in active]) for k in obs[active[0]]}
        actions, _ = model.predict(batch, deterministic=True)
        still = []
        for i, action in zip(active, actions, strict=True):
            obs[i], _, terminated, truncated, info = envs[i].step(int(action))
            if terminated or truncated:
                out[i] = _result(envs[i], started[i][1], info, terminated)
            else:
                still.append(i)
        active = still
    return [r for r in out if r is not None]


def _result(env: PathFollowEnv, info0: dict, info: dict, terminated: bool) -> EpisodeResult:
    """The result of an episode that has just ended (``info0``: its reset info)."""
    return EpisodeResult(
        bool(terminated),
        env.steps,
        float(info["path_m"]),
        int(info["occupied_s"]),
        int(info["exposure"]),
        float(info["min_clearance_m"]),
        float(info0["shortest_m"]),
        int(info["detour_s"]),
    )


def model_policy(model: Any) -> Policy:
    """An SB3 model's greedy (deterministic) action, as the heading it drives."""

    def act(env: PathFollowEnv, obs: dict | None) -> int | None:
        if obs is None:
            raise ValueError("a model's policy needs the observation")
        action, _ = model.predict(obs, deterministic=True)
        return env.heading_of(int(action))

    return act


def play_all(
    env: PathFollowEnv,
    episodes: Sequence[Episode],
    policies: Mapping[str, Policy],
    desc: str = "episodes",
) -> dict[str, list[EpisodeResult]]:
    """Every policy on every episode (the same episodes for all)."""
    out: dict[str, list[EpisodeResult]] = {name: [] for name in policies}
    for ep in tqdm(episodes, desc=desc, unit="episode", leave=False):
        for name, policy in policies.items():
            out[name].append(play(env, ep, policy))
    return out


def summarise(results: Sequence[EpisodeResult]) -> dict[str, float]:
    """Success rate; mean time, path length and relative time of successful episodes; mean
    occupied seconds, exposure, minimum clearance and detour seconds (a temporary object in
    the way) over all episodes."""
    ok = [r for r in results if r.success]
    out: dict[str, float] = {"episodes": len(results), "success": len(ok) / max(len(results), 1)}
    for key in ("time_s", "path_m"):
        out[key] = float(np.mean([getattr(r, key) for r in ok])) if ok else float("nan")
    for key in ("occupied_s", "exposure", "min_clearance_m", "detour_s"):
        out[key] = float(np.mean([getattr(r, key) for r in results]))
    return out


def paired_ratio(
    results: Sequence[EpisodeResult], reference: Sequence[EpisodeResult], key: str
) -> float:
    """Mean of ``key`` over episodes both policies finished, relative to ``reference``'s."""
    pairs = [(a, b) for a, b in zip(results, reference, strict=True) if a.success and b.success]
    if not pairs:
        return float("nan")
    den = sum(getattr(b, key) for _, b in pairs)
    return float(sum(getattr(a, key) for a, _ in pairs) / den) if den else float("nan")


def as_rows(results: Sequence[EpisodeResult]) -> list[dict[str, Any]]:
    """Episode results as plain dicts (for JSON)."""
    return [asdict(r) for r in results]


def compare(
    results: Mapping[str, Sequence[EpisodeResult]], reference: str = REFERENCE
) -> tuple[dict[str, dict[str, float]], dict[str, dict[str, float]]]:
    """Summaries per policy and each one's time relative to ``reference`` (paired)."""
    summary = {name: summarise(v) for name, v in results.items()}
    ratios = {
        name: {TIME_RATIO: paired_ratio(v, results[reference], "time_s")}
        for name, v in results.items()
    }
    return summary, ratios


def markdown(
    summary: dict[str, dict[str, dict[str, float]]],
    ratios: dict[str, dict[str, dict[str, float]]],
    reference: str = REFERENCE,
) -> str:
    """Markdown tables, one per group: every policy on the same episodes (exposures relative
    to ``reference``'s; n/a where it was not played or had none)."""
    lines = [
        "# RL path follower against the planning baselines",
        "",
        "Same episodes for every policy (held out: never seen in training). Time and path: "
        "means over successful episodes; time vs (a): paired over episodes both finished; "
        "occupied: seconds in a cell with a worker; exposure: worker-seconds shared with "
        "the robot's cell; clearance: distance to the nearest occupied cell centre (a proxy); "
        "detour: seconds a temporary object (cart, pallet) stood in the robot's way.",
        "",
    ]
    for group, rows in summary.items():
        n = int(next(iter(rows.values()))["episodes"])
        lines += [
            f"## {group} ({n} episodes)",
            "",
            (
                "| policy | success | time (s) | time vs (a) | path (m) | occupied (s) "
                "| exposure | exposure vs (a) | min clearance (m) | detour (s) |"
            ),
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        a = rows[reference]["exposure"] if reference in rows else 0.0
        for name, m in rows.items():
            rel = f"{m['exposure'] / a:.3f}" if a else "n/a"
            lines.append(
                f"| {POLICY_LABELS.get(name, name)} | {m['success']:.3f} | {m['time_s']:.1f} | "
                f"{ratios[group][name][TIME_RATIO]:.3f} | {m['path_m']:.1f} | "
                f"{m['occupied_s']:.2f} | {m['exposure']:.2f} | {rel} | "
                f"{m['min_clearance_m']:.2f} | {m['detour_s']:.1f} |"
            )
        lines.append("")
    return "\n".join(lines)
