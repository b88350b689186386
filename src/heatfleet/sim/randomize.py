"""Behaviour varied per run, so that forecasters are not tied to one simulator's habits.

Real workers will not move like the simulator's. With ``sim.randomize`` (:class:`BehaviourRanges`)
every run of the ``simulate`` stage draws its own :class:`Behaviour`: factors on the profiles'
walking speeds, work and coffee times, the coffee probability and the arrival, and the ORCA and
queueing parameters, each uniformly within its documented range (a quantity set to null keeps
today's value). ``sim.out_of_range`` adds evaluation runs whose quantities come from
:class:`OutOfRangeRanges`, each range wholly outside its training range. A run's draw depends on
its layout, worker count and seed alone: every quantity has a generator seeded from their hash
and its own name, so the job order, the backend and the process never matter, and narrowing one
range leaves the other quantities' draws alone. With ``sim.randomize: null`` nothing is drawn:
the profiles and parameters reach the simulation as they are.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable, Mapping
from typing import Annotated, Any, Literal, Self, get_args

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from heatfleet.sim.params import SimParams
from heatfleet.sim.profiles import WorkerProfiles

SEED_SALT = 0x5A17
"""Mixed with the run's layout, worker count and seed and a quantity's name into the seed of
that quantity's generator."""

MAX_SPEED_SCALE = 2.5
"""The greatest walking-speed factor: beyond it workers run, and the world's wall hash is sized
for walkers."""

Process = Literal["uniform", "poisson"]
_PAIR = Field(min_length=2, max_length=2)
SpeedSpan = Annotated[list[Annotated[float, Field(gt=0, le=MAX_SPEED_SCALE)]], _PAIR]
ScaleSpan = Annotated[list[Annotated[float, Field(gt=0)]], _PAIR]
ProbabilitySpan = Annotated[list[Annotated[float, Field(ge=0, le=1)]], _PAIR]
SecondsSpan = Annotated[list[Annotated[float, Field(ge=0)]], _PAIR]
PositiveSpan = Annotated[list[Annotated[float, Field(gt=0)]], _PAIR]
NeighboursSpan = Annotated[list[Annotated[int, Field(ge=0, le=32)]], _PAIR]
Processes = Annotated[list[Process], Field(min_length=1)]

PARAM_QUANTITIES = (
    "time_horizon",
    "neighbor_dist",
    "max_neighbors",
    "queue_join_dist",
    "step_up_dist",
)
"""The quantities whose value replaces the :class:`SimParams` field of the same name."""


class _Ranges(BaseModel):
    """Per varied quantity, its ``[min, max]`` (the arrival process: the processes drawn from)."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)

    @field_validator("*")
    @classmethod
    def _ordered(cls, span: list[Any] | None) -> list[Any] | None:
        if span is None:
            return span
        if isinstance(span[0], str):
            if len(set(span)) < len(span):
                raise ValueError(f"lists a process twice, got {span}")
        elif not span[0] < span[1]:
            raise ValueError(f"must be [min, max] with min < max, got {span}")
        return span

    def spans(self) -> dict[str, list[Any]]:
        """The ranges of the quantities that are set, by name (the null ones left out)."""
        return {k: v for k, v in self.model_dump().items() if v is not None}


class BehaviourRanges(_Ranges):
    """The training ranges (``sim.randomize``): each run draws every quantity uniformly in its
    range; null keeps today's value (the profiles' or ``sim``'s) in every run."""

    speed_scale: SpeedSpan | None = Field(default_factory=lambda: [0.85, 1.15])
    """Factor on the profiles' walking speed (mean, sd, min and max alike): 1.3 m/s becomes
    1.1-1.5 m/s, the span of mean free walking speeds pedestrian studies report across
    settings."""
    work_time_scale: ScaleSpan | None = Field(default_factory=lambda: [0.8, 1.25])
    """Factor on every station type's work time (mean and sd; the 1 s floor stays): operators
    and product mixes differ by a fifth either way (1/1.25 = 0.8)."""
    coffee_probability: ProbabilitySpan | None = Field(default_factory=lambda: [0.05, 0.2])
    """Probability of a coffee before a cycle, replacing the profiles': half to twice STAR's
    0.1."""
    coffee_time_scale: ScaleSpan | None = Field(default_factory=lambda: [0.75, 1.5])
    """Factor on the coffee time (mean and sd): STAR's 20 s becomes 15-30 s at the machine."""
    arrival_window_s: SecondsSpan | None = Field(default_factory=lambda: [120.0, 300.0])
    """Seconds over which the workers come in, replacing the profiles' (200 s): a shift start
    spread over two to five minutes."""
    arrival_process: Processes | None = Field(default_factory=lambda: list(get_args(Process)))
    """The arrival processes a run draws one of (both), replacing the profiles'."""
    time_horizon: PositiveSpan | None = Field(default_factory=lambda: [1.5, 3.0])
    """ORCA: seconds ahead collisions with workers are avoided (``sim``'s 2 s): people begin to
    give way one and a half to three seconds before they would meet."""
    neighbor_dist: PositiveSpan | None = Field(default_factory=lambda: [2.5, 4.0])
    """ORCA: metres within which other workers count (``sim``'s 3 m): two to three seconds of
    walking."""
    max_neighbors: NeighboursSpan | None = Field(default_factory=lambda: [6, 10])
    """ORCA: how many of the nearest workers count (``sim``'s 8), drawn as a whole number."""
    queue_join_dist: PositiveSpan | None = Field(default_factory=lambda: [2.0, 4.0])
    """Metres before a taken station a worker joins its queue (``sim``'s 3 m)."""
    step_up_dist: PositiveSpan | None = Field(default_factory=lambda: [0.75, 1.25])
    """Metres from its freed station at which a queue's head starts working (``sim``'s 1 m)."""


class OutOfRangeRanges(_Ranges):
    """The ranges of the out-of-range runs (``sim.out_of_range.ranges``), each wholly outside its
    training range (checked by :func:`check_outside`); null: drawn from the training range.

    The defaults describe one coherent other site beyond every training range: slower workers,
    longer work and coffee, a crowd at the gate, and more cautious avoidance and queueing."""

    speed_scale: SpeedSpan | None = Field(default_factory=lambda: [0.6, 0.75])
    """0.8-1.0 m/s: workers carrying loads, an older workforce, slippery floors."""
    work_time_scale: ScaleSpan | None = Field(default_factory=lambda: [1.5, 2.0])
    """Work takes half as long again to twice as long: new operators, a harder product."""
    coffee_probability: ProbabilitySpan | None = Field(default_factory=lambda: [0.3, 0.4])
    """A coffee before every third cycle or so."""
    coffee_time_scale: ScaleSpan | None = Field(default_factory=lambda: [2.0, 3.0])
    """40-60 s at the machine."""
    arrival_window_s: SecondsSpan | None = Field(default_factory=lambda: [30.0, 90.0])
    """Everyone within a minute and a half (a shift bus): a crowd at the gate."""
    arrival_process: Processes | None = None
    """Null: the training ranges hold both processes, so none lies outside."""
    time_horizon: PositiveSpan | None = Field(default_factory=lambda: [3.5, 5.0])
    """Giving way long before meeting."""
    neighbor_dist: PositiveSpan | None = Field(default_factory=lambda: [5.0, 6.0])
    """Heeding workers farther away."""
    max_neighbors: NeighboursSpan | None = Field(default_factory=lambda: [12, 16])
    """Heeding more of them."""
    queue_join_dist: PositiveSpan | None = Field(default_factory=lambda: [5.0, 6.0])
    """Queues that start farther out."""
    step_up_dist: PositiveSpan | None = Field(default_factory=lambda: [1.5, 2.0])
    """A queue's head starting work before it reaches the station."""

    @model_validator(mode="after")
    def _some(self) -> Self:
        if not self.spans():
            raise ValueError("every range is null: an out-of-range run needs one at least")
        return self


class Behaviour(BaseModel):
    """One run's drawn behaviour: the value of each varied quantity (None: not varied, today's
    value), named as in :class:`BehaviourRanges`, and the ranges it was drawn from."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    drawn_from: Literal["randomize", "out_of_range"]
    """``randomize``: the training ranges; ``out_of_range``: the out-of-range ones."""
    speed_scale: float | None = None
    work_time_scale: float | None = None
    coffee_probability: float | None = None
    coffee_time_scale: float | None = None
    arrival_window_s: float | None = None
    arrival_process: Process | None = None
    time_horizon: float | None = None
    neighbor_dist: float | None = None
    max_neighbors: int | None = None
    queue_join_dist: float | None = None
    step_up_dist: float | None = None

    def apply(
        self, profiles: WorkerProfiles, params: SimParams
    ) -> tuple[WorkerProfiles, SimParams]:
        """The profiles and simulation parameters of the run: ``profiles`` and ``params`` with
        this behaviour's values."""
        return self._profiles(profiles), self._params(params)

    def _profiles(self, profiles: WorkerProfiles) -> WorkerProfiles:
        data = profiles.model_dump()
        if self.speed_scale is not None:
            data["speed"] = {k: v * self.speed_scale for k, v in data["speed"].items()}
        if self.work_time_scale is not None:
            work = data["work_time"]
            data["work_time"] = {k: _scaled(d, self.work_time_scale) for k, d in work.items()}
        if self.coffee_time_scale is not None:
            data["coffee_time"] = _scaled(data["coffee_time"], self.coffee_time_scale)
        if self.coffee_probability is not None:
            data["coffee_probability"] = self.coffee_probability
        arrival = {"window_s": self.arrival_window_s, "process": self.arrival_process}
        data["arrival"].update({k: v for k, v in arrival.items() if v is not None})
        return WorkerProfiles.model_validate(data)

    def _params(self, params: SimParams) -> SimParams:
        update = {k: v for k in PARAM_QUANTITIES if (v := getattr(self, k)) is not None}
        return SimParams.model_validate({**params.model_dump(), **update})

    def record(self) -> dict[str, Any]:
        """JSON-friendly form, as the run's metadata keeps it (``source["behaviour"]``)."""
        return self.model_dump(mode="json")

    @classmethod
    def from_source(cls, source: Mapping[str, Any]) -> Behaviour | None:
        """The behaviour a run's metadata ``source`` records (None: a run without one, drawn
        with ``sim.randomize`` off or before it existed)."""
        data = source.get("behaviour")
        return None if data is None else cls.model_validate(data)


def _scaled(duration: dict[str, Any], factor: float) -> dict[str, Any]:
    """A :class:`~heatfleet.sim.profiles.Duration`'s mapping with mean and sd times ``factor``."""
    return {**duration, "mean": duration["mean"] * factor, "sd": duration["sd"] * factor}


def check_outside(training: BehaviourRanges, shifted: OutOfRangeRanges) -> None:
    """Check that every out-of-range range lies wholly outside its training range.

    Raises:
        ValueError: naming the first quantity whose out-of-range range overlaps (or touches) its
            training range, or has no training range (null in ``training``).
    """
    train = training.spans()
    for name, span in shifted.spans().items():
        if name not in train:
            raise ValueError(
                f"out_of_range.ranges.{name} needs a training range, but randomize.{name} is null"
            )
        if not _outside(span, train[name]):
            raise ValueError(
                f"out_of_range.ranges.{name} {span} must lie outside its training range "
                f"randomize.{name} {train[name]}"
            )


def _outside(span: list[Any], train: list[Any]) -> bool:
    """Whether ``span`` shares no value with ``train`` (processes: no process)."""
    if isinstance(span[0], str):
        return not set(span) & set(train)
    return bool(span[1] < train[0] or span[0] > train[1])


def draw(
    training: BehaviourRanges,
    layout: str,
    n_workers: int,
    seed: int,
    shifted: OutOfRangeRanges | None = None,
) -> Behaviour:
    """The behaviour of run ``(layout, n_workers, seed)``: each quantity drawn uniformly in its
    range of ``shifted`` (an out-of-range run) or, where that is null or there is none, of
    ``training`` (whole numbers for ``max_neighbors``, one of the processes for the arrival).

    The same arguments give the same behaviour in any process, order or backend.
    """
    spans = training.spans() | (shifted.spans() if shifted is not None else {})
    values = {k: _value(span, _generator(layout, n_workers, seed, k)) for k, span in spans.items()}
    return Behaviour(drawn_from="randomize" if shifted is None else "out_of_range", **values)


def _generator(layout: str, n_workers: int, seed: int, quantity: str) -> np.random.Generator:
    """The generator of one quantity of one run, seeded from their hash."""
    return np.random.default_rng([SEED_SALT, _digest(layout), n_workers, seed, _digest(quantity)])


def _digest(text: str) -> int:
    """A stable 64-bit hash of ``text`` (Python's ``hash`` of a string changes per process)."""
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "little")


def _value(span: list[Any], rng: np.random.Generator) -> Any:
    """One value of ``span``: a process, a whole number in ``[min, max]`` or a real in it."""
    if isinstance(span[0], str):
        return span[int(rng.integers(len(span)))]
    if isinstance(span[0], int):
        return int(rng.integers(span[0], span[1], endpoint=True))
    return float(rng.uniform(span[0], span[1]))


def coverage(behaviours: Iterable[Behaviour]) -> dict[str, dict[str, Any]]:
    """How the runs cover the ranges, per ``drawn_from``: the runs and, per varied quantity,
    the least and greatest value drawn (per arrival process, the runs that drew it)."""
    groups: dict[str, list[Behaviour]] = {}
    for b in behaviours:
        groups.setdefault(b.drawn_from, []).append(b)
    return {k: _group_coverage(group) for k, group in sorted(groups.items())}


def _group_coverage(group: list[Behaviour]) -> dict[str, Any]:
    """:func:`coverage` of the runs of one ``drawn_from``."""
    out: dict[str, Any] = {"runs": len(group)}
    for name in BehaviourRanges.model_fields:
        values = [v for b in group if (v := getattr(b, name)) is not None]
        if values and isinstance(values[0], str):
            out[name] = {p: values.count(p) for p in sorted(set(values))}
        elif values:
            out[name] = {"min": min(values), "max": max(values)}
    return out
