"""The RL path follower as a live follower (``serve.follower: agent``).

Each robot on a leg drives a :class:`~heatfleet.rl.env.PathFollowEnv` of its own whose
replayed run is the live loop's last frames: every second the robot is placed at the pose it
reported (:meth:`~heatfleet.rl.env.PathFollowEnv.place`) and the trained policy
(``models/rl/policy.pt``, the ``rl`` stage's) chooses its heading from the observation it was
trained on — the obstacles and the guidance around it, the occupancy of the current frame and
of the ``history_s`` seconds before, and, for a policy trained with forecast layers, the live
forecast at its horizons (the learned forecaster's beliefs with unobserved cells at the prior:
the RL tables' "agent with learned layers"). In the occupancy layers a cell no camera saw reads
as empty, as the forecaster reads it. Until the history (and the first forecast) is there, the
agent keeps its robots stopped; a robot's leg then starts the first second it is driven to a
new goal, and its elapsed-time scalar counts from then against the environment's limit for the
leg. A robot whose goal cannot be reached from where it stands is stopped (and logged).
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from heatfleet.config import RLEnvConfig
from heatfleet.errors import InputError
from heatfleet.forecast.predict import Box
from heatfleet.rl.agent import load_policy
from heatfleet.rl.env import PathFollowEnv
from heatfleet.rl.evaluate import model_policy
from heatfleet.rl.scenario import PlanningLayout, Point, RunFrames

logger = logging.getLogger(__name__)

MOTION = ("speed_mps", "substep_m", "goal_radius_m")
"""The ``rl.env`` keys a policy and the service must agree on (how a second's move is made)."""


class LiveBeliefs:
    """The live forecast as :class:`~heatfleet.rl.beliefs.Beliefs`, whatever run or second
    is asked (the live run has one second: now)."""

    history_s = 0

    def __init__(self, horizons: Sequence[int]) -> None:
        self.horizons = tuple(int(h) for h in horizons)
        self.now: NDArray[np.float32] | None = None
        """``[P, ny, nx]`` the latest forecast; None before the first."""

    def at(self, run: int, t: int, box: Box | None = None) -> NDArray[np.float32]:
        """Beliefs ``[H, ny*nx]`` at the horizons, from the latest forecast."""
        if self.now is None:
            raise ValueError("no forecast yet")
        rows = np.asarray(self.horizons) - 1
        out: NDArray[np.float32] = self.now[rows].reshape(len(rows), -1)
        return out


@dataclass
class _Leg:
    env: PathFollowEnv
    goal: Point
    t0: int
    bumped: bool = False


class LiveAgent:
    """The trained policy driving the live robots (see the module docstring).

    Args:
        layout: the site's layout.
        policy_file: a trained policy (:func:`heatfleet.rl.agent.load_policy`).
        forecast_p: the live forecaster's horizon (s); None without a forecaster.
        motion: the robots' motion as the service moves them (``rl.env``): the policy must
            have been trained with the same speed, sub-step and goal radius.

    Raises:
        InputError: naming the policy file when it is missing, needs forecast layers the
            live forecaster does not give, was trained with another motion, or its window
            does not fit the layout.
    """

    def __init__(
        self,
        layout: PlanningLayout,
        policy_file: Path,
        forecast_p: int | None,
        motion: RLEnvConfig,
    ) -> None:
        policy, self.cfg = load_policy(policy_file)
        c = self.cfg
        for key in MOTION:
            if getattr(c, key) != getattr(motion, key):
                raise InputError(
                    policy_file,
                    f"trained with rl.env.{key} = {getattr(c, key)}, the service moves robots "
                    f"with {getattr(motion, key)}",
                )
        if c.forecast != "none" and (forecast_p is None or max(c.horizons) > forecast_p):
            raise InputError(
                policy_file,
                f"trained with forecast layers at {list(c.horizons)} s; the live forecaster "
                f"gives {'none' if forecast_p is None else f'1 … {forecast_p} s'} "
                "(serve.forecaster)",
            )
        if c.window_cells > min(layout.grid.shape):
            raise InputError(policy_file, f"its {c.window_cells}-cell window exceeds the layout")
        self.layout = layout
        self._act = model_policy(policy)
        self.beliefs = LiveBeliefs(c.horizons) if c.forecast != "none" else None
        self.frames: deque[NDArray[np.uint8]] = deque(maxlen=c.history_s + 1)
        self.run: RunFrames | None = None
        """The last frames as the run the robots' environments replay (None: too few yet)."""
        self.legs: dict[str, _Leg] = {}
        station = next(iter(layout.access))
        self._pairs = {layout.key: [(station, station)]}  # never sampled: legs are placed

    def observe(self, counts: NDArray[np.integer], beliefs: NDArray[np.float32] | None) -> None:
        """Take the second's frame (counts ``[ny, nx]``) and forecast (``[P, ny, nx]``;
        None: none yet)."""
        self.frames.append(np.minimum(counts, 255).astype(np.uint8))
        if self.beliefs is not None:
            self.beliefs.now = beliefs
        ready = len(self.frames) == self.frames.maxlen and (
            self.beliefs is None or self.beliefs.now is not None
        )
        self.run = (
            RunFrames("live", self.layout.key, 0, 0, np.stack(self.frames)) if ready else None
        )

    def heading(self, robot_id: str, t: int, at: Point, goal: Point) -> int | None:
        """The heading (0..35) the policy drives ``robot_id`` along from ``at`` at second
        ``t`` towards ``goal``; None: stop (the policy's stop action, no history yet, or a
        goal it cannot reach from ``at``)."""
        run = self.run
        if run is None:
            return None
        now = run.frames.shape[0] - 1
        leg = self.legs.get(robot_id)
        if leg is None or leg.goal != goal:
            env = PathFollowEnv(
                {self.layout.key: self.layout}, [run], self._pairs, self.cfg, self.beliefs
            )
            try:
                env.start_leg(0, now, at, goal)
            except InputError as exc:
                logger.warning("robot %s stopped: %s", robot_id, exc)
                self.legs.pop(robot_id, None)
                return None
            leg = self.legs[robot_id] = _Leg(env, goal, t)
        else:
            leg.env.place(run, now, at[0], at[1], t - leg.t0, leg.bumped)
        return self._act(leg.env, leg.env.observation())

    def moved(self, robot_id: str, bumped: bool) -> None:
        """Whether the move just commanded to ``robot_id`` was cut short (its next
        observation's bump flag; False after a stop, as the environment has it)."""
        if robot_id in self.legs:
            self.legs[robot_id].bumped = bumped

    def end(self, robot_id: str) -> None:
        """Forget ``robot_id``'s leg (it is idle)."""
        self.legs.pop(robot_id, None)
