"""Numerical parameters of the crowd simulation, defined once.

:class:`SimParams` is what :class:`heatfleet.sim.simulation.Simulation` runs with and, extended
by :class:`heatfleet.config.SimConfig`, the schema of those keys of the ``sim`` config: every
field is a key of ``conf/sim/default.yaml``, whose values are these defaults.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator


class TemporaryObstacleParams(BaseModel):
    """Carts or pallets the simulator leaves in aisles for a while (STAR §1.1), workers walking
    around them (metres and seconds)."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)

    rate_per_h: float = Field(default=24.0, ge=0, le=3600)
    """Mean arrivals per hour (a Poisson process; 0: none)."""
    kind: Literal["cart", "pallet"] = "pallet"
    """What is left standing."""
    size_m: list[float] = Field(default_factory=lambda: [1.2, 0.8], min_length=2, max_length=2)
    """Footprint, length × width."""
    dwell_s: list[int] = Field(default_factory=lambda: [120, 600], min_length=2, max_length=2)
    """Seconds one stands, drawn uniformly in ``[min, max]``."""
    max_standing: int = Field(default=4, ge=1)
    """At most this many stand at once (an arrival beyond is dropped)."""
    passage_m: float = Field(default=1.2, gt=0)
    """Free floor kept all around one (walls, stations, other obstacles): workers pass."""
    aisle_band_m: float = Field(default=2.0, gt=0)
    """A spot's distance to the nearest wall or station exceeds the obstacle's half diagonal
    plus ``passage_m`` by at most this: obstacles stand in aisles, not in open halls."""
    keep_clear_m: float = Field(default=1.0, ge=0)
    """Floor kept free around access points, the heads of their queues and the gate."""

    @model_validator(mode="after")
    def _ordered(self) -> TemporaryObstacleParams:
        if min(self.size_m) <= 0:
            raise ValueError(f"size_m must be positive, got {self.size_m}")
        lo, hi = self.dwell_s
        if not 1 <= lo <= hi:
            raise ValueError(f"dwell_s must be [min, max] with 1 <= min <= max, got {self.dwell_s}")
        return self


class SimParams(BaseModel):
    """Numerical parameters of the simulation (distances in metres, times in seconds)."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)

    dt: float = Field(default=0.2, gt=0, le=1)
    """Time step; it divides one second."""
    neighbor_dist: float = Field(default=3.0, gt=0)
    """ORCA: how far away other workers are taken into account."""
    max_neighbors: int = Field(default=8, ge=0, le=32)
    """ORCA: how many of the nearest workers are taken into account."""
    time_horizon: float = Field(default=2.0, gt=0)
    """ORCA: how far ahead collisions with other workers are avoided."""
    time_horizon_obst: float = Field(default=1.0, gt=0)
    """ORCA: how far ahead collisions with walls are avoided."""
    arrive_tol: float = Field(default=0.35, gt=0)
    """A worker this close to its target's access point has arrived."""
    direct_dist: float = Field(default=1.0, ge=0)
    """Closer than this, a worker walks straight to its target instead of along the field."""
    queue_join_dist: float = Field(default=3.0, gt=0)
    """A worker this close to a taken target joins its queue."""
    step_up_dist: float = Field(default=1.0, gt=0)
    """A queue's head this close to its freed target starts working there."""
    stuck_after_s: float = Field(default=60.0, gt=0)
    """A walker making no progress this long counts as a stuck event."""
    temporary_obstacles: TemporaryObstacleParams = Field(default_factory=TemporaryObstacleParams)
    """Objects that come and go."""

    @field_validator("dt")
    @classmethod
    def _divides_one_second(cls, dt: float) -> float:
        if abs(round(1 / dt) * dt - 1) > 1e-9:
            raise ValueError(f"must divide one second (0.05, 0.1, 0.2, 0.25, 0.5), got {dt}")
        return dt
