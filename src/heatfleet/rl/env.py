"""The path-following environment (STAR §5.3): a robot drives from one station to another
through a replayed heatmap run; workers do not react to it (STAR step 10a).

Guidance. The robot follows a Field D* distance field to the goal (``rl.env.guidance``): by
default the average-heatmap cost map's (STAR §5.2–5.3: the RL follower rides on the planning
level's distance map), the obstacle-only field, or replanner (c)'s, renewed every second on the
current heatmap (``replan``). Progress is paid along the guidance field,
scaled by the start's obstacle-only distance over its guidance value so that an episode's
progress sums to its shortest distance in metres whatever the route (potential-based shaping:
it steers learning towards the planned route without changing which policy is best). The time
limit and the remaining distance are measured on the obstacle-only field.

Temporary objects. While a cart or pallet of the replayed run stands, its cells are obstacles:
the observation shows them, moves may not enter them and the guidance field goes around them
(:meth:`PathFollowEnv.guidance`); a second's progress is paid on the field of the second it
started in, so a field that changes under the robot costs it nothing. The time limit and the
remaining distance stay those of the empty layout.

Frame of reference. At every step the observation window and the agent's headings are
expressed relative to the frame heading ``h``: the guidance heading ``g`` (of the 36 headings,
the one whose 1-s move ends lowest on the guidance field, as the planning baselines choose: see
:func:`heatfleet.rl.motion.best_heading`), rounded to the agent's heading step when it has
fewer than 36 (``rl.env.actions``: 36 every 10°, or 4 every 90°). With ``n`` actions of
``36 / n`` heading steps each, action ``a < n`` drives along heading ``(h + a · 36 / n) mod 36``
(``a = 0``: the guidance, or the axis nearest it), action ``n`` stops. The same situation
rotated in the world is the same observation, so the policy learns avoidance once rather than
for every direction.

Observation (a dict):
    ``map`` ``[C, W, W]`` float32, rows forward and columns to the left of the guidance heading,
    centred on the robot: obstacles (1; outside the grid too; :attr:`motion_blocked`, so a
    fleet's robot sees the other robots' cells), the guidance (``guidance_layer``
    ``distance``: the field relative to the robot's ``(f - f_robot) / R`` clipped to [-1, 1],
    ``R`` the window's half width in metres, 1 on obstacles; ``path``: 1 on the cells of the
    steepest-descent path from the robot's cell, see :func:`descent_successors`), the current
    occupancy (1 where a worker is), the occupancy of each
    of the ``history_s`` seconds before (newest first, in the current window: where the workers
    came from), and one occupancy forecast per horizon (oracle or learned beliefs).
    ``scalars`` ``[4]``: remaining distance / 100 m (clipped to 1), the steepest descent's
    angle from the frame heading ``h`` over π (-1..1), elapsed / allowed time, whether the
    last move bumped.

Reward per step (weights in ``rl.env.reward``): ``progress`` × (scaled) metres gained,
minus ``time``, minus ``occupied`` × workers in the robot's cell and ``near`` × workers in the
eight cells around it (at the new second), minus ``bump`` when an obstacle cut the move short,
minus ``deviate`` per 10° between the heading driven and the guidance heading ``g``, plus
``goal`` on arrival; optionally (0 by default) minus ``proximity`` × the workers within
``proximity_m``, each weighted ``1 - d / proximity_m`` by its distance, and minus ``entry`` ×
the first forecast layer's belief, as observed before the move, in a cell the robot enters.
(The progress lost by driving 10° off the guidance is 1.5 % of a metre, too little for DQN to
tell the neighbouring headings apart; ``deviate`` makes following the guidance the default that
avoidance must beat.) An episode ends at the goal (terminated) or after ``time_factor`` × the
shortest time + ``slack_s`` (truncated, at most ``max_episode_s``).

Every step's ``info`` carries the episode's running totals: ``occupied_s`` (seconds in a cell
with a worker), ``exposure`` (worker-seconds shared with the robot's cell), ``path_m`` and
``min_clearance_m`` (distance to the nearest occupied cell centre, capped at the window's half
width: a proxy, the heatmap knows cells, not bodies), ``detour_s`` (seconds a standing
temporary object lengthened the way to the goal by more than half a cell), plus
``is_success`` and the step's ``progress`` (guidance metres gained, as rewarded).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from heatfleet.config import RLEnvConfig
from heatfleet.errors import InputError
from heatfleet.lattice import value_and_gradient, value_at
from heatfleet.planning.costmap import worker_cost
from heatfleet.planning.fields import distance_fields, nodes_around
from heatfleet.planning.goals import point_goal
from heatfleet.rl.beliefs import Beliefs, OracleBeliefs
from heatfleet.rl.motion import HEADING_STEP, N_HEADINGS, Stride, best_heading, move
from heatfleet.rl.scenario import (
    Closure,
    Episode,
    PlanningLayout,
    Point,
    RunFrames,
    sample_episodes,
)

N_SCALARS = 4


def observation_space(cfg: RLEnvConfig) -> spaces.Dict:
    """The observation space of ``cfg``: ``map`` ``[C, W, W]`` (3 layers, one per second of
    ``history_s`` and one per forecast horizon unless ``forecast`` is ``none``) and
    ``scalars``."""
    n_layers = 3 + cfg.history_s + (len(cfg.horizons) if cfg.forecast != "none" else 0)
    window = cfg.window_cells
    return spaces.Dict(
        {
            "map": spaces.Box(-1.0, 1.0, (n_layers, window, window), np.float32),
            "scalars": spaces.Box(-1.0, 1.0, (N_SCALARS,), np.float32),
        }
    )


def window_offsets(w: int) -> NDArray[np.float64]:
    """Window sample offsets ``[36, W*W, 2]`` in cells: for each guidance heading, the cell
    centres of a ``W × W`` window whose rows run forward and columns to the left."""
    r = (w - 1) / 2
    u, v = np.meshgrid(np.arange(w) - r, np.arange(w) - r, indexing="ij")
    u, v = u.ravel(), v.ravel()
    th = np.arange(N_HEADINGS) * HEADING_STEP
    c, s = np.cos(th)[:, None], np.sin(th)[:, None]
    return np.stack([u * c - v * s, u * s + v * c], axis=-1)


class PathFollowEnv(gym.Env):
    """Drive from a start station to a goal station through replayed workers.

    Args:
        layouts: layouts by id.
        runs: recorded runs of those layouts (workers replayed).
        pairs: (start, goal) station pairs per layout to sample episodes from.
        cfg: ``rl.env``.
        beliefs: forecast layers (default: the oracle at ``cfg.horizons``; ignored when
            ``cfg.forecast`` is ``none``).
        workers: sample only runs with this many workers (None: any; see :meth:`set_workers`).

    Attributes:
        run_index: the replayed run's index into ``runs`` (set by :meth:`start_leg`).
        closure: the cells the run's temporary objects close this second (the robot's own
            cell open; None when none stands).
        blocked: ``[ny, nx]`` the layout's obstacles and the cells of :attr:`closure`: what
            the observation shows, the guidance heading and the baselines avoid.
        motion_blocked: ``[ny, nx]`` cells the robot may not drive into during the next step:
            :attr:`blocked`, renewed every second; the fleet adds the other robots' cells
            before each step.

    Raises:
        InputError: when the observation window does not fit the map, a run's layout is unknown
            or a run is too short for an episode.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 1}  # type: ignore[misc]  # gym.make reads the class's; gymnasium types it per instance

    def __init__(
        self,
        layouts: dict[str, PlanningLayout],
        runs: Sequence[RunFrames],
        pairs: dict[str, list[tuple[str, str]]],
        cfg: RLEnvConfig,
        beliefs: Beliefs | None = None,
        workers: int | None = None,
        render_mode: str | None = None,
    ) -> None:
        super().__init__()
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise InputError("render_mode", f"{render_mode!r}: expected None or 'rgb_array'")
        self.render_mode = render_mode
        self.layouts, self.runs, self.pairs, self.cfg = layouts, list(runs), pairs, cfg
        for r in self.runs:
            if r.layout_id not in layouts:
                raise InputError(r.name, f"layout {r.layout_id!r} is not among the layouts loaded")
            lay = layouts[r.layout_id]
            if r.frames.shape[1:] != lay.grid.shape:
                raise InputError(r.name, f"frames {r.frames.shape[1:]} on grid {lay.grid.shape}")
            if cfg.window_cells > min(lay.grid.shape):
                raise InputError(
                    "rl.env.window_cells",
                    f"{cfg.window_cells} cells is larger than layout {lay.key!r} "
                    f"({lay.grid.nx} x {lay.grid.ny} cells)",
                )
            if not pairs.get(r.layout_id):
                raise InputError(r.name, "its layout has no start-goal pair to drive")
        self.beliefs: Beliefs | None = None
        if cfg.forecast != "none":
            self.beliefs = (
                beliefs if beliefs is not None else OracleBeliefs(self.runs, cfg.horizons)
            )
        w = cfg.window_cells
        self.observation_space = observation_space(cfg)
        self.action_space = spaces.Discrete(cfg.actions + 1)
        self.stop_action = cfg.actions
        self._per = N_HEADINGS // cfg.actions  # heading steps per action
        self._offsets = window_offsets(w)
        self._radius_m = (w - 1) / 2
        self.workers = workers
        self.trace: list[tuple[int, float, float]] = []

    # -- episode pool ---------------------------------------------------------------------------
    def set_workers(self, workers: int | None) -> None:
        """Sample later episodes from runs with ``workers`` workers (the curriculum's stage)."""
        if workers is not None and not any(r.n_workers == workers for r in self.runs):
            raise InputError("rl.curriculum.workers", f"no run with {workers} workers")
        self.workers = workers

    @property
    def episode_frames(self) -> int:
        """Seconds of recording one episode can use, forecast horizons included (shown or not:
        every variant of the environment draws the same episodes)."""
        return self.cfg.max_episode_s + max(self.cfg.horizons) + 1

    def _sample(self) -> Episode:
        pool = [k for k, r in enumerate(self.runs) if self.workers in (None, r.n_workers)]
        k = pool[int(self.np_random.integers(len(pool)))]
        return sample_episodes(
            self.np_random, self.runs, self.pairs, 1, self.episode_frames, [k], self.history_s
        )[0]

    @property
    def history_s(self) -> int:
        """Seconds of recording an episode needs before its first second: the history layers'
        and the forecast layers'."""
        beliefs = self.beliefs.history_s if self.beliefs is not None else 0
        return max(self.cfg.history_s, beliefs)

    # -- gymnasium API --------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, NDArray[np.float32]], dict[str, Any]]:
        """Start an episode: ``options={"episode": Episode}`` replays that one, else one is
        sampled from the runs of the current stage."""
        super().reset(seed=seed)
        ep = (options or {}).get("episode") or self._sample()
        run = self.runs[ep.run]
        lay = self.layouts[run.layout_id]
        if ep.t0 < self.history_s or ep.t0 + self.episode_frames > run.frames.shape[0]:
            raise InputError(run.name, f"episode at t0 = {ep.t0} s does not fit its recording")
        info = self.start_leg(ep.run, ep.t0, lay.access[ep.start], lay.access[ep.goal],
                              (ep.start, ep.goal))  # fmt: skip
        return self.observation(), info

    def start_leg(
        self,
        run: int,
        t: int,
        start: Point,
        goal: Point,
        names: tuple[str, str] | None = None,
    ) -> dict[str, Any]:
        """Place the robot at ``start`` at second ``t`` of run ``run`` (an index into the runs)
        with the goal ``goal``, and restart the running totals: a leg of a longer drive (the
        fleet's robots drive leg after leg through one recording). :meth:`observation` then
        gives what the policy sees.

        Returns:
            ``shortest_m`` (obstacle-only metres to the goal) and ``limit_s``.

        Raises:
            InputError: when the goal is unreachable from the start (``names``: the stations,
                for the message).
        """
        r = self.runs[run]
        lay = self.layouts[r.layout_id]
        self.run_index, self.run, self.layout = run, r, lay
        self.goal = goal
        c = self.cfg
        self._stride = Stride(c.speed_mps, c.substep_m, goal, c.goal_radius_m)
        self.distance = lay.field(self.goal, "obstacles")
        self.x, self.y, self.t = start[0], start[1], t
        self.closure: Closure | None = None  # :meth:`_at_second` sets this second's
        self.field = self.guidance(self.cfg.guidance)
        self.f = value_at(self.field, lay.grid, self.x, self.y)
        self.d = value_at(self.distance, lay.grid, self.x, self.y)
        if not (math.isfinite(self.f) and math.isfinite(self.d)):
            what = f"station {names[1]!r}" if names else f"goal {goal}"
            where = f"station {names[0]!r}" if names else f"{start}"
            raise InputError(f"layout {lay.key}", f"{what} is unreachable from {where}")
        self.shortest_m = self.d
        self._scale = self.d / self.f if self.f > 0 else 1.0  # guidance units -> metres
        self.limit = min(
            self.cfg.max_episode_s,
            math.ceil(self.cfg.time_factor * self.d / self.cfg.speed_mps) + self.cfg.slack_s,
        )
        self.steps, self.t, self.bumped = 0, t, False
        self.totals = {
            "occupied_s": 0,
            "exposure": 0,
            "path_m": 0.0,
            "min_clearance_m": self._radius_m,
            "detour_s": 0,
        }
        self.trace = [(self.t, self.x, self.y)]
        self._belief: NDArray[np.float32] | None = None  # the forecast layers last observed
        self._set_field(self.field)
        self._at_second()
        return {"shortest_m": self.shortest_m, "limit_s": self.limit}

    def place(self, run: RunFrames, t: int, x: float, y: float, steps: int, bumped: bool) -> None:
        """Put the robot of the current leg at ``(x, y)`` at second ``t`` of ``run`` (a run of
        the leg's layout standing in for the one it started on), ``steps`` seconds into the
        leg, its last move cut short or not (``bumped``): a robot moved from outside, as the
        live loop's are. :meth:`observation` then gives what the policy sees."""
        self.runs[self.run_index] = self.run = run
        self.x, self.y, self.t, self.steps, self.bumped = x, y, t, steps, bumped
        self._belief = None
        self._at_second()
        self.d = value_at(self.distance, self.layout.grid, self.x, self.y)

    def obstacles_at(self, t: int) -> NDArray[np.bool_]:
        """``[ny, nx]`` the cells blocked during second ``t`` of the current run: the layout's
        obstacles and the temporary objects standing then."""
        return self.layout.blocked_with(self.run.closure(t))

    def guidance(self, kind: str) -> NDArray[np.float64]:
        """The distance field of ``kind`` (``obstacles`` | ``costmap`` | ``replan``: on the
        cost map plus this second's workers, see :class:`~heatfleet.config.RLEnvConfig`) to
        the goal around the temporary objects of this second (:attr:`closure`), or, when the
        robot is shut in by them, the one of the empty layout."""
        lay = self.layout
        if self.closure is not None:
            f = self._field(kind, self.closure)
            if math.isfinite(value_at(f, lay.grid, self.x, self.y)):
                return f
        return self._field(kind, None)

    def _field(self, kind: str, closure: Closure | None) -> NDArray[np.float64]:
        """The layout's cached field of a static ``kind``, or this second's replanned one."""
        lay = self.layout
        if kind != "replan":
            return lay.field(self.goal, kind, closure)
        cost = lay.cost + worker_cost(self.run.frames[self.t], self.cfg.replan_cost)
        return closed_field(lay, cost, self.goal, closure, self._reads())

    def _reads(self) -> NDArray[np.bool_] | None:
        """The nodes of the guidance field this second reads (the rotated window's cells, the
        moves of the look-ahead); None (all) when the guidance layer walks a path down it."""
        if self.cfg.guidance_layer == "path":
            return None
        reach = self._radius_m * math.sqrt(2.0) + self.cfg.speed_mps + self.layout.grid.cell
        return nodes_around(self.layout.grid, self.x, self.y, reach)

    def _at_second(self) -> None:
        """The current second's obstacles and guidance: :attr:`closure` (the temporary objects
        standing, the robot's own cell open), :attr:`blocked` (and a fresh
        :attr:`motion_blocked`), the guidance field and its value and heading at the robot."""
        lay = self.layout
        closure = self.run.closure(self.t)
        self.closure = None if closure is None else closure.opened(lay.grid, [(self.x, self.y)])
        self.blocked = lay.blocked_with(self.closure)
        self.motion_blocked = self.blocked
        field = self.guidance(self.cfg.guidance)
        if field is not self.field:
            self._set_field(field)
        self.f, gx, gy = value_and_gradient(self.field, lay.grid, self.x, self.y)
        self.detoured = self._detoured()
        self._guide(gx, gy)

    def _detoured(self) -> bool:
        """Whether the temporary objects standing lengthen the way to the goal by more than
        half a cell: on the guidance field, or the obstacle-only one for ``replan`` guidance
        (whose field changes with the workers every second)."""
        if self.closure is None:
            return False
        lay = self.layout
        if self.cfg.guidance == "replan":
            around, empty = self.guidance("obstacles"), lay.field(self.goal, "obstacles")
            f = value_at(around, lay.grid, self.x, self.y)
        else:
            around, empty, f = self.field, lay.field(self.goal, self.cfg.guidance), self.f
        return around is not empty and f > value_at(empty, lay.grid, self.x, self.y) + (
            0.5 * lay.grid.cell
        )

    def _set_field(self, field: NDArray[np.float64]) -> None:
        """Follow ``field`` (and its cell-centre values)."""
        self.field, self._field_c = field, _centres(field)
        self._next: NDArray[np.int64] | None = None  # its descent successors, when asked for

    def _guide(self, gx: float, gy: float) -> None:
        """The guidance heading ``g`` (:func:`best_heading` on the guidance field, else the last
        one), the frame heading ``h`` (``g`` rounded to the agent's heading step) and the offset
        of the steepest descent from ``h``."""
        lay = self.layout
        best = best_heading(lay.grid, self.blocked, self.field, self.x, self.y, self.stride())
        descent = math.isfinite(gx) and math.isfinite(gy) and math.hypot(gx, gy) > 1e-12
        self.g = best if best is not None else getattr(self, "g", 0)
        self.h = round(self.g / self._per) * self._per % N_HEADINGS
        self.g_offset = 0.0
        if descent:
            off = (math.atan2(-gy, -gx) - self.h * HEADING_STEP + math.pi) % (2 * math.pi) - math.pi
            self.g_offset = max(-1.0, min(1.0, off / math.pi))

    def stride(self) -> Stride:
        """One second's move: the robot's speed, its sub-step and the goal it stops at (the
        leg's, set by :meth:`start_leg`)."""
        return self._stride

    def heading_of(self, action: int) -> int | None:
        """The absolute heading (0..35) ``action`` drives along from this state; None: stop.

        Raises:
            ValueError: when ``action`` is not one of :attr:`action_space`'s.
        """
        a = int(action)
        if not 0 <= a <= self.stop_action:
            raise ValueError(f"action {a} is not in 0..{self.stop_action}")
        return None if a == self.stop_action else (self.h + a * self._per) % N_HEADINGS

    def step(
        self, action: int
    ) -> tuple[dict[str, NDArray[np.float32]], float, bool, bool, dict[str, Any]]:
        """One second: move along the heading of ``action`` (or stop), advance the replay,
        score."""
        return self.drive(self.heading_of(action))

    def drive(
        self, heading: int | None
    ) -> tuple[dict[str, NDArray[np.float32]], float, bool, bool, dict[str, Any]]:
        """:meth:`step` by absolute heading (0..35; None: stop), whatever the agent's action
        set: how the planning baselines and the fleet's sidesteps move."""
        g, belief = self.g, self._belief
        cell0 = self.layout.grid.cell_at(self.x, self.y)
        reached, truncated, info = self.advance(heading)
        reward = self._reward(info, heading, g, cell0, belief)
        return self.observation(), reward, reached, truncated, info

    def advance(self, heading: int | None) -> tuple[bool, bool, dict[str, Any]]:
        """:meth:`drive` without its reward and observation, for drivers that read neither (the
        field followers, the fleet): whether the goal was reached, whether time ran out, and
        the step's ``info`` (its ``progress``: guidance metres gained)."""
        lay = self.layout
        x0, y0 = self.x, self.y
        reached = bumped = False
        if heading is not None:
            m = move(lay.grid, self.motion_blocked, self.x, self.y, heading, self.stride())
            self.x, self.y, reached, bumped = m.x, m.y, m.reached, m.bumped
        self.t += 1
        self.steps += 1
        progress = self._scale * (self.f - value_at(self.field, lay.grid, self.x, self.y))
        self._at_second()  # the guidance of the new second: progress was paid on the old one
        self.d = value_at(self.distance, lay.grid, self.x, self.y)
        count, near, clearance = self._workers_around()
        self.bumped = bumped
        self.trace.append((self.t, self.x, self.y))
        truncated = not reached and self.steps >= self.limit
        tot = self.totals
        tot["occupied_s"] += int(count > 0)
        tot["exposure"] += count
        tot["path_m"] += math.hypot(self.x - x0, self.y - y0)
        tot["min_clearance_m"] = min(tot["min_clearance_m"], clearance)
        tot["detour_s"] += int(self.detoured)
        info = {"count": count, "near": near, "bumped": bumped, "is_success": reached,
                "progress": progress, **tot}  # fmt: skip
        return reached, truncated, info

    def _reward(
        self,
        info: dict[str, Any],
        heading: int | None,
        g: int,
        cell0: tuple[int, int],
        belief: NDArray[np.float32] | None,
    ) -> float:
        """The reward of the step :meth:`advance` has just made (``info``) along ``heading``
        from the cell ``cell0``, the guidance heading then ``g`` and the forecast layers then
        observed ``belief`` (see the module)."""
        w = self.cfg.reward
        reward = (
            w.progress * info["progress"]
            - w.time
            - w.occupied * info["count"]
            - w.near * info["near"]
            - (w.bump if info["bumped"] else 0.0)
            - (w.deviate * _turn(heading, g) if heading is not None else 0.0)
            + (w.goal if info["is_success"] else 0.0)
        )
        if w.proximity > 0:
            reward -= w.proximity * self._proximity(w.proximity_m)
        if w.entry > 0 and belief is not None:
            reward -= w.entry * self._entered(cell0, belief)
        return float(reward)

    # -- observation ----------------------------------------------------------------------------
    def _workers_around(self) -> tuple[int, int, float]:
        """Workers in the robot's cell and in the 8 around it, and the distance (m) to the
        nearest occupied cell centre within the window (the window's half width if none)."""
        g = self.layout.grid
        frame = self.run.frames[self.t]
        i, j = g.cell_at(self.x, self.y)
        count = int(frame[j, i])
        near = int(frame[max(j - 1, 0) : j + 2, max(i - 1, 0) : i + 2].sum()) - count
        r = int(self._radius_m / g.cell)
        j0, i0 = max(j - r, 0), max(i - r, 0)
        jj, ii = np.nonzero(frame[j0 : j + r + 1, i0 : i + r + 1])
        if len(jj) == 0:
            return count, near, self._radius_m
        cx = g.x0 + (ii + i0 + 0.5) * g.cell
        cy = g.y0 + (jj + j0 + 0.5) * g.cell
        return count, near, float(min(np.hypot(cx - self.x, cy - self.y).min(), self._radius_m))

    def _proximity(self, radius_m: float) -> float:
        """Workers of the current second within ``radius_m`` of the robot (and within the
        window), each weighted ``1 - d / radius_m`` by its cell centre's distance ``d``."""
        g = self.layout.grid
        i, j = g.cell_at(self.x, self.y)
        r = int(min(radius_m, self._radius_m) / g.cell) + 1
        j0, i0 = max(j - r, 0), max(i - r, 0)
        patch = self.run.frames[self.t, j0 : j + r + 1, i0 : i + r + 1]
        jj, ii = np.nonzero(patch)
        if len(jj) == 0:
            return 0.0
        d = np.hypot(
            g.x0 + (ii + i0 + 0.5) * g.cell - self.x, g.y0 + (jj + j0 + 0.5) * g.cell - self.y
        )
        return float((patch[jj, ii] * np.clip(1.0 - d / radius_m, 0.0, None)).sum())

    def _entered(self, cell0: tuple[int, int], belief: NDArray[np.float32]) -> float:
        """The first forecast layer's belief ``belief`` (``[H, ny*nx]``, seen at the decision)
        in the cell the robot is in now, if it left ``cell0`` for it (else 0)."""
        i, j = self.layout.grid.cell_at(self.x, self.y)
        if (i, j) == cell0:
            return 0.0
        return float(belief[0, j * self.layout.grid.nx + i])

    def render(self) -> NDArray[np.uint8] | None:
        """With ``render_mode="rgb_array"``: the current second as an RGB array ``[ny * 4,
        nx * 4, 3]`` (:func:`heatfleet.rl.render.rgb_frame`); else None."""
        return _render(self) if self.render_mode == "rgb_array" else None

    def observation(self) -> dict[str, NDArray[np.float32]]:
        """The observation of the current state (see the module docstring)."""
        g = self.layout.grid
        off = self._offsets[self.h]
        i = np.floor((self.x - g.x0) / g.cell + off[:, 0]).astype(np.int64)
        j = np.floor((self.y - g.y0) / g.cell + off[:, 1]).astype(np.int64)
        inside = (i >= 0) & (i < g.nx) & (j >= 0) & (j < g.ny)
        flat = np.where(inside, j * g.nx + i, 0)
        layers = [
            np.where(inside, self.motion_blocked.ravel()[flat], True).astype(np.float32),
            self._guidance_layer(flat, inside),
            *(
                np.where(inside, self.run.frames[self.t - k].ravel()[flat] > 0, False).astype(
                    np.float32
                )
                for k in range(self.cfg.history_s + 1)
            ),
        ]
        if self.beliefs is not None:
            ji, ii = j[inside], i[inside]  # the robot's cell is always inside
            box = (int(ji.min()), int(ji.max()) + 1, int(ii.min()), int(ii.max()) + 1)
            b = self._belief = self.beliefs.at(self.run_index, self.t, box)
            layers.extend(np.where(inside, b[:, flat], 0.0).astype(np.float32))
        w = self.cfg.window_cells
        scalars = np.array(
            [
                min(self.d / 100.0, 1.0),
                self.g_offset,
                min(self.steps / self.limit, 1.0),
                float(self.bumped),
            ],
            dtype=np.float32,
        )
        return {"map": np.stack(layers).reshape(-1, w, w), "scalars": np.clip(scalars, -1, 1)}

    def _guidance_layer(
        self, flat: NDArray[np.int64], inside: NDArray[np.bool_]
    ) -> NDArray[np.float32]:
        """The window's guidance layer ``[W*W]`` at the flat cells ``flat`` (see the module)."""
        if self.cfg.guidance_layer == "path":
            g = self.layout.grid
            if self._next is None:
                self._next = descent_successors(self._field_c, self.blocked, g.nx)
            i, j = g.cell_at(self.x, self.y)
            path = descent_path(self._next, j * g.nx + i, 2 * self.cfg.window_cells)
            return (inside & np.isin(flat, path)).astype(np.float32)
        rel = np.clip((self._field_c[flat] - self.f) / self._radius_m, -1.0, 1.0)
        return np.where(inside, rel, 1.0).astype(np.float32)


def closed_field(
    layout: PlanningLayout,
    cost: NDArray[np.float64],
    goal: Point,
    closure: Closure | None,
    settle: NDArray[np.bool_] | None = None,
) -> NDArray[np.float64]:
    """``[ny+1, nx+1]`` the Field D* field to ``goal`` on ``cost`` ``[ny, nx]`` with the cells
    ``closure`` closes as obstacles (the goal's own cell kept open; None: none), settled on the
    nodes ``settle`` only when given (:func:`heatfleet.planning.fields.distance_fields`)."""
    return distance_fields([closed_problem(layout, cost, goal, closure)], settle=[settle])[0]


def closed_problem(
    layout: PlanningLayout, cost: NDArray[np.float64], goal: Point, closure: Closure | None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The costs ``[ny, nx]`` with the cells ``closure`` closes as obstacles (the goal's own
    cell kept open; None: none) and the goal's node values ``[ny+1, nx+1]`` on them."""
    if closure is not None:
        cost = np.where(closure.opened(layout.grid, [goal]).cells, np.inf, cost)
    return cost, point_goal(layout.grid, cost, *goal)


def descent_successors(
    centres: NDArray[np.float64], blocked: NDArray[np.bool_], nx: int
) -> NDArray[np.int64]:
    """Each cell's next cell down a distance field: of its 8 neighbours (a diagonal one only
    with both side cells free, as the robot moves), the free one with the lowest value, when
    that is lower than its own; else -1.

    Args:
        centres: ``[ny*nx]`` the field at cell centres (``inf`` where undefined).
        blocked: ``[ny, nx]`` cells the path may not enter.
        nx: cells a row.

    Returns:
        ``[ny*nx]`` flat successor indices (-1: none, at the goal or shut in).
    """
    ny = blocked.shape[0]
    v = np.where(blocked.ravel(), np.inf, centres).reshape(ny, nx)
    pad = np.pad(v, 1, constant_values=np.inf)
    free = np.pad(~blocked, 1, constant_values=False)
    best = v.copy()
    succ = np.full((ny, nx), -1, dtype=np.int64)
    jj, ii = np.mgrid[0:ny, 0:nx]
    for dj in (-1, 0, 1):
        for di in (-1, 0, 1):
            if dj == di == 0:
                continue
            nb = pad[1 + dj : 1 + dj + ny, 1 + di : 1 + di + nx]
            if dj and di:  # no corner cutting
                row = free[1 + dj : 1 + dj + ny, 1 : 1 + nx]
                sides = row & free[1 : 1 + ny, 1 + di : 1 + di + nx]
                nb = np.where(sides, nb, np.inf)
            better = nb < best
            best = np.where(better, nb, best)
            succ = np.where(better, (jj + dj) * nx + ii + di, succ)
    return succ.ravel()


def descent_path(succ: NDArray[np.int64], start: int, max_cells: int) -> NDArray[np.int64]:
    """The flat cells from ``start`` down :func:`descent_successors` ``succ``, at most
    ``max_cells`` of them."""
    path = [start]
    while len(path) < max_cells and succ[path[-1]] >= 0:
        path.append(int(succ[path[-1]]))
    return np.asarray(path, dtype=np.int64)


def _turn(a: int, b: int) -> int:
    """Heading steps (of 10°) between headings ``a`` and ``b``."""
    d = (a - b) % N_HEADINGS
    return min(d, N_HEADINGS - d)


def _render(env: PathFollowEnv) -> NDArray[np.uint8]:
    """The current second as :func:`heatfleet.rl.render.rgb_frame` draws it."""
    from heatfleet.rl.render import rgb_frame

    g = env.layout.grid
    belief = None
    if env.beliefs is not None:
        belief = env.beliefs.at(env.run_index, env.t)[-1].reshape(g.shape)
    trail = [(x, y) for _, x, y in env.trace]
    closed = None if env.closure is None else env.closure.cells
    frame = env.run.frames[env.t]
    return rgb_frame(g, env.layout.blocked, frame, belief, trail, env.goal, temporary=closed)


def _centres(field: NDArray[np.float64]) -> NDArray[np.float64]:
    """The bilinear field at cell centres, flat ``[ny*nx]`` (``inf`` where undefined)."""
    # not lattice.blend at u = v = 0.5, which adds the corners in another order (other bits)
    c = 0.25 * (field[:-1, :-1] + field[1:, :-1] + field[:-1, 1:] + field[1:, 1:])
    return np.where(np.isnan(c), np.inf, c).ravel()
