"""Typed configuration: Hydra composition of ``conf/`` and validation with dotted-path errors.

``conf/`` is the single source of truth; ``params.yaml`` is its composition (DVC's Hydra
composition writes it on ``dvc exp run -S …``). Every stage validates what it reads against
:class:`HeatfleetConfig`, so a wrong type or an out-of-range value fails before any work with
the key's dotted path: ``heatmap.human_radius_m must be > 0, got -1``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, cast

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from heatfleet.errors import ConfigError
from heatfleet.followers import LIVE, Follower, ReplanMode
from heatfleet.io import read_yaml_mapping
from heatfleet.sim.params import SimParams
from heatfleet.sim.profiles import WorkerProfiles
from heatfleet.sim.randomize import BehaviourRanges, OutOfRangeRanges, check_outside
from heatfleet.split import Split

if TYPE_CHECKING:
    from pydantic_core import ErrorDetails


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class PathsConfig(_Strict):
    """Where inputs and outputs live, relative to the repository root."""

    external: str
    data: str = "data"
    models: str = "models"
    reports: str = "reports"


class StarFactoryConfig(_Strict):
    """The STAR factory: the deliverable's own layout (an Objects.xml in ``paths.external``)."""

    id: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    objects_xml: str
    cell_m: float = Field(gt=0)
    bounds: list[float] | None = Field(default=None, min_length=4, max_length=4)


class GeneratorConfig(_Strict):
    """WFC layout generation (see :class:`heatfleet.layout.generate.GeneratorParams`)."""

    width_cells: int = Field(gt=0)
    height_cells: int = Field(gt=0)
    cell_m: float = Field(gt=0)
    tile_cells: int = Field(gt=0)
    n: int = Field(ge=2, le=4)
    symmetry: Literal[1, 2, 4, 8]
    heuristic: Literal["entropy", "mrv", "scanline"]
    """:data:`heatfleet.layout.wfc.Heuristic`, spelt out: config does not import layout (whose
    WFC loads numba), and tests/layout/test_wfc.py checks that the choices agree."""
    gate_tiles: int = Field(gt=0)
    max_station_cells: int = Field(gt=0)
    max_attempts: int = Field(gt=0, le=100_000)


class ConstraintsConfig(_Strict):
    """What an accepted layout satisfies (see :class:`heatfleet.layout.constraints.Constraints`)."""

    stations_per_type: list[int] = Field(min_length=2, max_length=2)
    coffee_machines: list[int] = Field(min_length=2, max_length=2)
    min_free_share: float = Field(ge=0, le=1)
    worker_radius_m: float = Field(gt=0)


class TiledConfig(_Strict):
    """Layouts by the simple tiled model (see
    :class:`heatfleet.layout.generate_tiled.TiledParams`); the cell size is
    ``layout.generator.cell_m``."""

    tileset: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    tiles_x: int = Field(ge=4)
    tiles_y: int = Field(ge=4)
    gate_tiles: int = Field(gt=0)
    main_aisles: bool
    station_rows: list[str]
    """The subsets whose layouts get fixed station rows along the cross aisle."""
    heuristic: Literal["entropy", "mrv", "scanline"]
    max_attempts: int = Field(gt=0, le=100_000)


class LayoutConfig(_Strict):
    """Layouts: the palette, the STAR factory, the WFC model and its generator, the
    constraints and the structure an accepted layout needs."""

    palette: dict[str, str]
    star_factory: StarFactoryConfig
    samples: list[str] = Field(min_length=1)
    count: int = Field(ge=0)
    model: Literal["overlapping", "tiled"]
    generator: GeneratorConfig
    tiled: TiledConfig
    constraints: ConstraintsConfig
    min_aisle_m: float = Field(gt=0)
    """Stations must lie on aisles at least this wide that lead to the gate (tiled layouts;
    the statistics of every layout)."""
    door_max_m: float = Field(gt=0)
    """The widest opening a room's door may be (rooms of the statistics; tiled layouts need a
    door for every room)."""
    min_room_m2: float = Field(gt=0)
    """The smallest walled area counted as a room."""


class HeatmapConfig(_Strict):
    """Heatmap semantics."""

    human_radius_m: float = Field(gt=0)
    frame_rate_hz: float = Field(gt=0, le=1)


class DetectionScene(_Strict):
    """One file of real detections."""

    file: str
    format: Literal["csv", "eth-obsmat", "eth-ucy"]
    frame_period_s: float | None = Field(default=None, gt=0)


class DetectionsConfig(_Strict):
    """Real tracks → heatmaps."""

    cell_m: float = Field(gt=0)
    max_gap_s: float = Field(gt=0)
    max_seconds: int | None = Field(default=None, gt=0)
    render_seconds: int = Field(ge=1)
    scenes: dict[str, DetectionScene]
    use: list[str] = Field(min_length=1)


class CostmapConfig(_Strict):
    """Average heatmap → cost map → distance fields."""

    thresholds: list[float] = Field(min_length=1)
    level_costs: list[float] = Field(min_length=2)
    robot_radius_m: float = Field(ge=0)
    figures: int = Field(ge=0)


class OutOfRangeConfig(_Strict):
    """Evaluation runs whose behaviour lies outside the training ranges (``sim.out_of_range``):
    layouts × worker counts × seeds, each run drawing its behaviour from ``ranges``. Their
    seeds must have no role in the split (checked by the ``simulate`` stage), so that no stage
    trains, selects or tests on them."""

    layouts: Literal["all"] | list[str] = "all"
    worker_counts: list[Annotated[int, Field(gt=0)]] = Field(min_length=1)
    seeds: list[Annotated[int, Field(ge=0)]] = Field(min_length=1)
    ranges: OutOfRangeRanges = Field(default_factory=OutOfRangeRanges)


class SimConfig(SimParams):
    """Crowd simulation runs: which runs (layouts × worker counts × seeds), how they are run and
    shown, the simulation's numerical parameters (the keys of :class:`SimParams`), and the
    behaviour varied per run (:mod:`heatfleet.sim.randomize`)."""

    layouts: Literal["all"] | list[str]
    worker_counts: list[int] = Field(min_length=1)
    seeds: list[int] = Field(min_length=1)
    duration_s: int = Field(gt=0)
    trajectories: Literal["none", "first", "all"]
    backend: Literal["loky", "ray"]
    n_jobs: int = Field(ge=1)
    render_seconds: int = Field(ge=1)
    randomize: BehaviourRanges | None = None
    """The ranges each run draws its behaviour from (None: off, every run as the profiles and
    parameters say)."""
    out_of_range: OutOfRangeConfig | None = None
    """Extra runs with behaviour outside ``randomize``'s ranges (None: none)."""

    @model_validator(mode="after")
    def _out_of_range(self) -> SimConfig:
        if self.out_of_range is not None:
            if self.randomize is None:
                raise ValueError(
                    "out_of_range needs randomize (its runs lie outside randomize's ranges), "
                    "but randomize is null"
                )
            check_outside(self.randomize, self.out_of_range.ranges)
        return self

    def params(self) -> SimParams:
        """The numerical parameters alone, as :class:`heatfleet.sim.simulation.Simulation`
        takes them."""
        return SimParams.model_validate(self.model_dump(include=set(SimParams.model_fields)))


class ForecastModelConfig(_Strict):
    """One forecaster to train (see :func:`heatfleet.forecast.models.build_model`)."""

    kind: Literal["cnn", "stgnn"]
    q: int = Field(ge=1)
    edge_mode: Literal["learnable", "none", "transferable"] | None = None
    hidden: int = Field(default=32, ge=1)
    dropout: float = Field(default=0.2, ge=0, lt=1)
    lr: float = Field(gt=0)
    weight_decay: float = Field(ge=0)
    epochs: int = Field(ge=1)
    layouts: Literal["graph", "seen"]
    every: int = Field(default=1, ge=1)
    crop: int | None = Field(default=None, ge=4)
    scheme: Literal["direct", "rollout"] = "direct"
    """A CNN's: one multi-horizon head, or STAR's one-step model rolled out over the horizon."""
    schedule: Literal["constant", "cosine"] = "constant"
    """Learning rate over training: constant, or cosine-annealed per step to 1 % at the end."""
    patience: int | None = Field(default=None, ge=1)
    """Stop after this many epochs without a better validation loss (None: run every epoch);
    the weights kept are always the epoch with the best validation loss."""
    evaluate: list[Literal["graph", "held_out", "real", "out_of_range"]] | None = None
    """The test sets of ``forecast.evaluate`` this model is evaluated on (None: all)."""


class ForecastStridesConfig(_Strict):
    """Window stride (s) per split."""

    train: int = Field(ge=1)
    val: int = Field(ge=1)
    test: int = Field(ge=1)


class ForecastPatternConfig(_Strict):
    """The local-pattern reference (``heatfleet.forecast.pattern``): the key's neighbourhood
    radius (cells) and frames, the prior's bins, the shrinkage towards the prior (in
    observations) and the stride (s) of the training frames it counts."""

    frames: int = Field(ge=1)
    radius: int = Field(ge=0)
    prior_bins: int = Field(ge=1)
    shrink: float = Field(gt=0)
    stride: int = Field(ge=1)

    @model_validator(mode="after")
    def _fits_a_key(self) -> ForecastPatternConfig:
        bits = self.frames * (2 * self.radius + 1) ** 2 + math.ceil(math.log2(self.prior_bins + 1))
        if bits > 62:
            raise ValueError(
                f"a key of {self.frames} frames of radius {self.radius} and "
                f"{self.prior_bins} prior bins needs {bits} bits, more than 62"
            )
        return self


class ForecastConfig(_Strict):
    """Heatmap forecasters (workflow step 7, STAR §4)."""

    q: int = Field(ge=1)
    p: int = Field(ge=1)
    summary_s: int = Field(default=40, ge=1)
    """The means of the summaries, tables and targets cover the first ``summary_s`` seconds
    (STAR's STGNN predicts 40 s; its CNN's Tables 2–3 go to 60)."""
    features: list[Literal["wall", "coffee", "workbench"]]
    target: Literal["occupancy", "counts"]
    workers: list[int] | None = None
    graph_layout: str = Field(min_length=1)
    stride: ForecastStridesConfig
    batch_size: int = Field(ge=1)
    pattern: ForecastPatternConfig
    train: list[str]
    models: dict[str, ForecastModelConfig]
    accelerator: Literal["cpu", "gpu", "auto"]
    devices: int = Field(ge=1)
    real_scenes: list[str]
    real_stride: int = Field(ge=1)
    evaluate: list[Literal["graph", "held_out", "real", "out_of_range"]] = Field(min_length=1)

    @model_validator(mode="after")
    def _known_models(self) -> ForecastConfig:
        unknown = [m for m in self.train if m not in self.models]
        if unknown:
            raise ValueError(f"forecast.train names {unknown}, not in forecast.models")
        if self.summary_s > self.p:
            raise ValueError(f"forecast.summary_s ({self.summary_s}) must be <= p ({self.p})")
        for name, m in self.models.items():
            if m.kind == "stgnn" and m.edge_mode is None:
                raise ValueError(f"forecast.models.{name}.edge_mode is required for an stgnn")
        return self


class RLRewardConfig(_Strict):
    """Reward weights of the path follower (per step of one second)."""

    progress: float = Field(ge=0)
    time: float = Field(ge=0)
    occupied: float = Field(ge=0)
    near: float = Field(ge=0)
    goal: float = Field(ge=0)
    bump: float = Field(ge=0)
    deviate: float = Field(ge=0)
    proximity: float = Field(default=0.0, ge=0)
    """Per worker within ``proximity_m`` of the robot, weighted ``1 - d / proximity_m`` by its
    cell centre's distance ``d``: exposure weighted by count and by proximity."""
    proximity_m: float = Field(default=2.0, gt=0)
    entry: float = Field(default=0.0, ge=0)
    """On entering a cell: × the observation's first forecast layer there (the belief, at the
    decision, that a worker is in it ``horizons[0]`` seconds later). Needs forecast layers."""


class RLEnvConfig(_Strict):
    """The path-following environment (``heatfleet.rl.env``)."""

    speed_mps: float = Field(gt=0)
    substep_m: float = Field(gt=0)
    goal_radius_m: float = Field(gt=0)
    window_cells: int = Field(ge=3)
    guidance: Literal["costmap", "obstacles", "replan"]
    """The field the robot follows: the cost map's, the obstacle-only one, or ``replan``:
    replanner (c)'s, recomputed every second on the cost map plus ``replan_cost`` per worker
    of the current heatmap."""
    replan_cost: float = Field(default=20.0, ge=0)
    """Cost per worker in a cell (half of it next to one) of the ``replan`` guidance (as
    ``rl.baselines.occupied_cost`` for (c))."""
    guidance_layer: Literal["distance", "path"] = "distance"
    """How the observation shows the guidance: its distance field, or the path down it (the
    default: what the policies trained before the choice existed saw)."""
    actions: Literal[4, 36] = 36
    """Headings the agent chooses among, besides stopping: 36 (every 10°) or 4 (every 90°)."""
    history_s: int = Field(ge=0)
    """Seconds of past heatmaps in the observation, beside the current one."""
    forecast: Literal["oracle", "learned", "none"]
    horizons: list[int] = Field(min_length=1)
    forecaster: str = Field(min_length=1)
    time_factor: float = Field(ge=1)
    slack_s: int = Field(ge=0)
    max_episode_s: int = Field(gt=0)
    min_path_m: float = Field(ge=0)
    max_path_m: float | None = Field(default=None, gt=0)
    reward: RLRewardConfig


class RLCurriculumConfig(_Strict):
    """Stages over worker counts, promoted on the evaluation success rate."""

    workers: list[int] = Field(min_length=1)
    threshold: float = Field(gt=0, le=1)
    eval_every: int = Field(ge=1)
    eval_episodes: int = Field(ge=1)
    max_stage_steps: int = Field(ge=1)


class RLTrainConfig(_Strict):
    """Double DQN hyperparameters (SB3 names where they exist)."""

    timesteps: int = Field(ge=1)
    n_envs: int = Field(ge=1)
    learning_rate: float = Field(gt=0)
    buffer_size: int = Field(ge=1)
    learning_starts: int = Field(ge=0)
    batch_size: int = Field(ge=1)
    gamma: float = Field(gt=0, le=1)
    train_freq: int = Field(ge=1)
    gradient_steps: int = Field(ge=1)
    target_update_interval: int = Field(ge=1)
    exploration_fraction: float = Field(gt=0, le=1)
    exploration_final_eps: float = Field(ge=0, le=1)
    features_dim: int = Field(ge=1)
    channels: list[int] = Field(min_length=1)
    net_arch: list[int]
    threads: int = Field(ge=1)
    device: Literal["cpu", "cuda", "auto"]
    n_steps: int = Field(default=1, ge=1)
    """Steps of the returns the Q-targets bootstrap after (:mod:`heatfleet.rl.replay`)."""
    per_alpha: float = Field(default=0.0, ge=0, le=1)
    """Prioritised replay's exponent (0: uniform replay, SB3's buffer)."""
    per_beta: float = Field(default=0.4, gt=0, le=1)
    """Prioritised replay's importance-sampling exponent at the start (annealed to 1)."""


class RLBeliefsConfig(_Strict):
    """The learned forecaster's beliefs precomputed for the replayed runs (stage
    ``beliefs``): the horizons kept (the agent's learned layers and replanner (e) read them),
    histories per forecaster call and parallel jobs."""

    horizons: list[int] = Field(min_length=1)
    batch: int = Field(ge=1)
    n_jobs: int = Field(ge=1)


class RLBaselinesConfig(_Strict):
    """Planning baselines (c)–(e): cost added per worker in a cell when replanning, and how
    far ahead (d) and (e) look."""

    occupied_cost: float = Field(ge=0)
    horizon_s: int = Field(ge=0)
    replan: ReplanMode
    """How (c)–(e) get their field every second (the same values either way)."""


class RLEvaluateConfig(_Strict):
    """Held-out evaluation: episodes per group and worker counts evaluated."""

    seed: int = Field(ge=0)
    """Draws the evaluation episodes (not the training seed: agents trained with other seeds
    play the same episodes)."""
    episodes: int = Field(ge=1)
    workers: list[int] = Field(min_length=1)
    gif_seconds: int = Field(ge=1)
    learned_forecast: bool
    n_jobs: int = Field(ge=1)


class RLConfig(_Strict):
    """The RL path follower (workflow step 10)."""

    env: RLEnvConfig
    curriculum: RLCurriculumConfig
    train: RLTrainConfig
    beliefs: RLBeliefsConfig
    baselines: RLBaselinesConfig
    evaluate: RLEvaluateConfig

    @model_validator(mode="after")
    def _consistent(self) -> RLConfig:
        for key, hs in (
            ("env.horizons", self.env.horizons),
            ("beliefs.horizons", self.beliefs.horizons),
        ):
            if any(h < 1 for h in hs) or sorted(set(hs)) != hs:
                raise ValueError(f"{key} must be increasing seconds >= 1, got {hs}")
        if self.env.reward.entry > 0 and self.env.forecast == "none":
            raise ValueError(
                "env.reward.entry > 0 reads the forecast layers: with env.forecast=none set "
                "env.reward.entry=0"
            )
        absent = sorted(set(self.env.horizons) - set(self.beliefs.horizons))
        if absent:
            raise ValueError(
                f"env.horizons {absent} are not among beliefs.horizons {self.beliefs.horizons}: "
                "the learned layers are read from the beliefs stage"
            )
        return self


class FleetTasksConfig(_Strict):
    """Logistic tasks as a Poisson stream between working-station types."""

    rate_per_h: float = Field(gt=0)
    pairs: list[list[int]] = Field(min_length=1)
    priority_weights: list[float] = Field(min_length=1)
    due_s: list[float] = Field(min_length=1)

    @model_validator(mode="after")
    def _consistent(self) -> FleetTasksConfig:
        if any(len(p) != 2 for p in self.pairs):
            raise ValueError(
                f"pairs must be [origin type, destination type] pairs, got {self.pairs}"
            )
        if len(self.priority_weights) != len(self.due_s):
            raise ValueError("priority_weights and due_s need one value per priority level")
        if min(self.priority_weights) < 0 or sum(self.priority_weights) <= 0:
            raise ValueError("priority_weights must be >= 0 with a positive sum")
        if min(self.due_s) <= 0:
            raise ValueError(f"due_s must be > 0, got {self.due_s}")
        return self


class FleetRobotsConfig(_Strict):
    """The AMRs (their speed is the path follower's, ``rl.env.speed_mps``)."""

    count: int = Field(ge=1)
    battery_s: float = Field(gt=0)
    charge_rate: float = Field(gt=0)
    recharge_below: float = Field(ge=0, lt=1)
    resume_above: float = Field(gt=0, le=1)
    handling_s: int = Field(ge=0)

    @model_validator(mode="after")
    def _charging(self) -> FleetRobotsConfig:
        if self.resume_above <= self.recharge_below:
            raise ValueError(
                f"resume_above ({self.resume_above}) must be above recharge_below "
                f"({self.recharge_below})"
            )
        return self


class FleetRunConfig(_Strict):
    """The recorded runs the fleet works through (stage ``fleet_runs``)."""

    workers: int = Field(ge=0)
    seed: int = Field(ge=0)
    duration_s: int = Field(gt=0)


class FleetUrgencyConfig(_Strict):
    """The priority-aware follower (:class:`heatfleet.fleet.urgency.Steering`)."""

    follower: Follower
    """Drives the urgent tasks: a planning baseline that needs no beliefs."""
    priorities: list[int]
    """Priorities whose tasks are always urgent."""
    slack_s: float = Field(ge=0)
    """A task with less slack to its due time than this is urgent."""
    compare: list[Follower]
    """Followers the fleet stage also runs priority-aware (rows ``<follower>_urgent``)."""

    @model_validator(mode="after")
    def _baseline(self) -> FleetUrgencyConfig:
        if self.follower in ("agent", "replan_learned"):
            raise ValueError(
                f"follower must be a planning baseline that needs no beliefs, got {self.follower!r}"
            )
        return self


class FleetConfig(_Strict):
    """The fleet level (STAR §5.1)."""

    tasks: FleetTasksConfig
    robots: FleetRobotsConfig
    charger: Literal["auto"] | list[float]
    yield_s: int = Field(ge=1)
    follower: Follower
    compare: list[Follower] = Field(min_length=1)
    urgency: FleetUrgencyConfig
    layouts: list[str] = Field(min_length=1)
    run: FleetRunConfig
    gif_start_s: int = Field(ge=0)
    gif_seconds: int = Field(ge=1)
    n_jobs: int = Field(ge=1)

    @model_validator(mode="after")
    def _consistent(self) -> FleetConfig:
        if isinstance(self.charger, list) and len(self.charger) != 2:
            raise ValueError(f"charger must be auto or [x, y] in metres, got {self.charger}")
        if self.follower not in self.compare:
            raise ValueError(f"follower {self.follower!r} must be one of compare {self.compare}")
        if len(set(self.compare)) != len(self.compare):
            raise ValueError(f"compare lists a follower twice: {self.compare}")
        return self


class TrackingConfig(_Strict):
    """MLflow tracking."""

    uri: str | None = None
    experiment: str = Field(min_length=1)


class SplitConfig(_Strict):
    """The one split of runs (:class:`heatfleet.split.Split`): seeds by role, layouts held out."""

    train_seeds: list[int] = Field(min_length=1)
    val_seeds: list[int] = Field(min_length=1)
    test_seeds: list[int] = Field(min_length=1)
    test_layouts: list[str]

    def rule(self) -> Split:
        """The split as the stages use it."""
        return Split(
            tuple(self.train_seeds),
            tuple(self.val_seeds),
            tuple(self.test_seeds),
            tuple(self.test_layouts),
        )

    @model_validator(mode="after")
    def _disjoint(self) -> SplitConfig:
        self.rule()  # raises ValueError naming the seeds in two lists
        return self


class ServeCamerasConfig(_Strict):
    """The live loop's cameras: a cameras file, or ``cols × rows`` overlapping tiles."""

    file: str | None = None
    cols: int = Field(default=2, ge=1)
    rows: int = Field(default=2, ge=1)
    overlap_m: float = Field(default=2.0, ge=0)


class ServeAssemblyConfig(_Strict):
    """Detections → frames (:mod:`heatfleet.serve.assembly`)."""

    merge_m: float = Field(default=0.5, ge=0)
    min_confidence: float = Field(default=0.3, ge=0, le=1)
    camera_timeout_s: float = Field(default=3.0, gt=0)
    max_ahead_s: float = Field(default=30.0, gt=0)
    human_radius_m: float = Field(default=0.3, gt=0)


class ServeLimitsConfig(_Strict):
    """What one request and the ingest queue may hold."""

    batch_max: int = Field(default=5000, ge=1)
    queue_max: int = Field(default=256, ge=1)
    body_max_bytes: int = Field(default=2_000_000, ge=1024)


class ServeConfig(_Strict):
    """The live loop, ``heatfleet serve`` (:mod:`heatfleet.serve`)."""

    layout: str = Field(min_length=1)
    forecaster: str | None
    host: str
    port: int = Field(ge=0, le=65535)
    token_env: str = Field(min_length=1)
    record_dir: str | None
    segment_s: int = Field(ge=1)
    robots: int = Field(ge=0)
    occupied_cost: float = Field(ge=0)
    horizon_s: int = Field(ge=0)
    follower: Follower
    replan: ReplanMode
    """How the replanning followers get their robots' fields every second."""
    threads: int = Field(ge=1)
    cameras: ServeCamerasConfig
    assembly: ServeAssemblyConfig
    limits: ServeLimitsConfig

    @model_validator(mode="after")
    def _live(self) -> ServeConfig:
        if self.follower not in LIVE:
            raise ValueError(
                f"follower {self.follower!r} cannot run live; expected one of {', '.join(LIVE)}"
            )
        return self


class HeatfleetConfig(_Strict):
    """The whole composed configuration (``params.yaml``)."""

    profile_name: Literal["tiny", "small", "full"]
    seed: int = Field(ge=0)
    paths: PathsConfig
    layout: LayoutConfig
    heatmap: HeatmapConfig
    detections: DetectionsConfig
    workers: WorkerProfiles
    split: SplitConfig
    sim: SimConfig
    costmap: CostmapConfig
    forecast: ForecastConfig
    rl: RLConfig
    fleet: FleetConfig
    serve: ServeConfig
    tracking: TrackingConfig

    @model_validator(mode="after")
    def _roles(self) -> HeatfleetConfig:
        split = self.split.rule()
        loose = [s for s in self.sim.seeds if s not in split.seeds]
        if loose:
            raise ValueError(
                f"sim.seeds {loose} have no role in split (train_seeds, val_seeds, test_seeds)"
            )
        if self.fleet.run.seed not in split.test_seeds:
            raise ValueError(
                f"fleet.run.seed {self.fleet.run.seed} must be in split.test_seeds "
                f"{list(split.test_seeds)}: the fleet's recordings are evaluated runs"
            )
        return self


_MESSAGES = {
    "greater_than": "must be > {gt}",
    "greater_than_equal": "must be >= {ge}",
    "less_than": "must be < {lt}",
    "less_than_equal": "must be <= {le}",
    "int_type": "must be an integer",
    "float_type": "must be a number",
    "string_type": "must be a string",
    "bool_type": "must be true or false",
    "missing": "is required",
    "extra_forbidden": "is not a known key",
    "literal_error": "must be one of {expected}",
    "too_short": "must have at least {min_length} item(s)",
    "string_too_short": "must have at least {min_length} character(s)",
    "string_pattern_mismatch": "must match {pattern}",
    "dict_type": "must be a mapping",
    "list_type": "must be a list",
    "tuple_type": "must be a list",
    "too_long": "must have at most {max_length} item(s)",
}


def _dotted(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "<root>"


def _describe(err: ErrorDetails) -> str:
    template = _MESSAGES.get(err["type"])
    ctx = {
        k: int(v) if isinstance(v, float) and v.is_integer() else v
        for k, v in err.get("ctx", {}).items()
    }
    what = template.format(**ctx) if template else err["msg"]
    if err["type"] in ("missing", "extra_forbidden"):
        return f"{_dotted(err['loc'])} {what}"
    if err["type"] == "value_error":  # a model's own check: its message says what is wrong
        return f"{_dotted(err['loc'])}: {err['msg'].removeprefix('Value error, ')}"
    return f"{_dotted(err['loc'])} {what}, got {err['input']!r}"


def validate(data: dict[str, Any], source: str = "config") -> HeatfleetConfig:
    """Validate a composed config mapping.

    Raises:
        ConfigError: one line per problem, each naming the key's dotted path, what was expected
            and what was given (``heatmap.human_radius_m must be > 0, got -1``).
    """
    try:
        cfg = HeatfleetConfig.model_validate(data)
    except ValidationError as exc:
        lines = [_describe(e) for e in exc.errors()]
        raise ConfigError(f"{source}: " + "; ".join(lines)) from None
    if any(n <= 0 for n in cfg.sim.worker_counts):
        raise ConfigError(f"{source}: sim.worker_counts must be > 0, got {cfg.sim.worker_counts}")
    c = cfg.costmap
    if len(c.level_costs) != len(c.thresholds) + 1:
        raise ConfigError(
            f"{source}: costmap.level_costs must have one value more than costmap.thresholds "
            f"({len(c.thresholds) + 1}), got {len(c.level_costs)}"
        )
    if any(b <= a for a, b in zip(c.thresholds, c.thresholds[1:], strict=False)):
        raise ConfigError(f"{source}: costmap.thresholds must increase, got {c.thresholds}")
    for name in cfg.detections.use:
        if name not in cfg.detections.scenes:
            raise ConfigError(
                f"{source}: detections.use names {name!r}, which is not one of "
                f"detections.scenes ({', '.join(cfg.detections.scenes)})"
            )
    return cfg


def repo_root(start: str | Path | None = None) -> Path:
    """The project root: ``$HEATFLEET_ROOT``, else the nearest folder up holding
    ``conf/config.yaml``."""
    env = os.environ.get("HEATFLEET_ROOT")
    if env:
        return Path(env).resolve()
    here = Path(start or Path.cwd()).resolve()
    for folder in (here, *here.parents):
        if (folder / "conf" / "config.yaml").is_file():
            return folder
    raise ConfigError(f"no conf/config.yaml in {here} or above; run from the heatfleet repository")


PACKAGED_CONF = Path(__file__).resolve().parent / "conf"
"""The ``conf/`` installed with the package (in a checkout: the repository's own)."""


def conf_dir(root: str | Path | None = None) -> Path:
    """The ``conf/`` to compose: the project's (:func:`repo_root`) when there is one, else the
    copy installed with the package, so the CLI works outside a checkout."""
    try:
        return repo_root(root) / "conf"
    except ConfigError:
        if (PACKAGED_CONF / "config.yaml").is_file():
            return PACKAGED_CONF
        raise


def compose(overrides: list[str] | None = None, root: str | Path | None = None) -> dict[str, Any]:
    """Compose ``conf/config.yaml`` with Hydra overrides and validate it.

    Returns:
        The plain, resolved mapping (what ``params.yaml`` holds).
    """
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    try:
        with initialize_config_dir(config_dir=str(conf_dir(root)), version_base="1.3"):
            cfg = hydra_compose(config_name="config", overrides=list(overrides or []))
    except (HydraException, OmegaConfBaseException) as exc:
        first = str(exc).strip().splitlines()[0]
        raise ConfigError(f"conf/: cannot compose with overrides {overrides}: {first}") from None
    container = OmegaConf.to_container(cfg, resolve=True)
    assert isinstance(container, dict)
    data = cast(dict[str, Any], container)  # a composed config's keys are strings
    validate(data, "conf/")
    return data


def compose_under(overrides: list[str], root: Path, out: Path) -> dict[str, Any]:
    """A composition whose outputs (``paths.data``, ``models``, ``reports``) and MLflow store
    lie under ``out``, inputs still from ``root``'s ``paths.external`` (tests and benchmarks
    running stages away from the repository's own outputs)."""
    params = compose(overrides, root)
    params["paths"].update(
        external=str((root / params["paths"]["external"]).resolve()),
        data=str(out / "data"),
        models=str(out / "models"),
        reports=str(out / "reports"),
    )
    params["tracking"]["uri"] = f"sqlite:///{out / 'mlflow.db'}"
    return params


def load_params(path: str | Path = "params.yaml") -> tuple[dict[str, Any], HeatfleetConfig]:
    """Read and validate ``params.yaml``: the raw mapping and the typed config."""
    data = read_yaml_mapping(path, "not found; compose it with `heatfleet config write-params`")
    return data, validate(data, str(path))


def to_yaml(data: dict[str, Any]) -> str:
    """YAML text of a config mapping, keys in their composed order."""
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)


def flatten(data: Mapping[str, Any], sep: str = ".", prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}}`` → ``{"a.b": 1}`` (lists kept as values), for MLflow params."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, sep, f"{name}{sep}"))
        else:
            out[name] = value
    return out
