"""Worker-behaviour profiles (workflow step 5): generic, independent of any layout.

A profile has a population share and a cycle of station types; work times are drawn per type;
before each cycle a worker takes a coffee with some probability. Defaults are STAR's
Engineer1–4 (STAR D5.8 §3.2): 30 s at types 1, 2, 4, 5, 7, 8 and 10 s at 3 and 6, coffee 0.1.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from heatfleet.errors import ConfigError
from heatfleet.io import read_yaml_mapping


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Duration(_Strict):
    """A random duration in seconds: normal (clipped at ``min``), uniform or exponential."""

    dist: Literal["normal", "uniform", "exponential", "fixed"] = "normal"
    mean: float = Field(gt=0)
    sd: float = Field(default=0.0, ge=0)
    min: float = Field(default=1.0, gt=0)

    def draw(self, rng: np.random.Generator) -> float:
        """One duration (s), at least ``min``."""
        if self.dist == "fixed":
            value = self.mean
        elif self.dist == "normal":
            value = rng.normal(self.mean, self.sd)
        elif self.dist == "uniform":
            value = rng.uniform(self.mean - self.sd * 3**0.5, self.mean + self.sd * 3**0.5)
        else:
            value = rng.exponential(self.mean)
        return float(max(value, self.min))


class Profile(_Strict):
    """One kind of worker."""

    share: float = Field(gt=0, le=1)
    cycle: list[int] = Field(min_length=1)

    @model_validator(mode="after")
    def _types(self) -> Profile:
        bad = [t for t in self.cycle if not 1 <= t <= 8]
        if bad:
            raise ValueError(f"cycle holds station types outside 1..8: {bad}")
        return self


class Speed(_Strict):
    """Walking speed (m/s), normal and clipped."""

    mean: float = Field(gt=0)
    sd: float = Field(ge=0)
    min: float = Field(gt=0)
    max: float = Field(gt=0)


class Arrival(_Strict):
    """When workers come in through the gate: evenly or as a Poisson process within a window."""

    process: Literal["uniform", "poisson"] = "uniform"
    window_s: float = Field(ge=0)


class WorkerProfiles(_Strict):
    """The whole worker-profile file."""

    profiles: dict[str, Profile] = Field(min_length=1)
    work_time: dict[str, Duration]
    """Work time per station type, keys ``type1`` … ``type8``."""
    coffee_probability: float = Field(ge=0, le=1)
    coffee_time: Duration
    speed: Speed
    radius_m: float = Field(gt=0, le=1)
    arrival: Arrival

    @model_validator(mode="after")
    def _consistent(self) -> WorkerProfiles:
        total = sum(p.share for p in self.profiles.values())
        if abs(total - 1.0) > 1e-6:
            raise ValueError(f"profile shares must sum to 1, got {total:g}")
        bad = [k for k in self.work_time if k not in {f"type{t}" for t in range(1, 9)}]
        if bad:
            raise ValueError(f"work_time keys must be type1..type8, got {bad}")
        needed = {t for p in self.profiles.values() for t in p.cycle}
        missing = sorted(t for t in needed if f"type{t}" not in self.work_time)
        if missing:
            raise ValueError(f"work_time lacks station types {missing} used by the cycles")
        if self.speed.min > self.speed.max:
            raise ValueError("speed.min must be <= speed.max")
        return self

    def work(self, station_type: int) -> Duration:
        """The work-time distribution of a station type."""
        return self.work_time[f"type{station_type}"]

    def station_types(self) -> set[int]:
        """Every station type some profile visits."""
        return {t for p in self.profiles.values() for t in p.cycle}

    def assign(self, n: int, rng: np.random.Generator) -> list[str]:
        """Profiles of ``n`` workers: shares rounded by largest remainder, order shuffled."""
        names = list(self.profiles)
        exact = np.array([self.profiles[k].share for k in names]) * n
        counts = np.floor(exact).astype(int)
        for k in np.argsort(-(exact - counts), kind="stable")[: n - counts.sum()]:
            counts[k] += 1
        out = [name for name, c in zip(names, counts, strict=True) for _ in range(c)]
        rng.shuffle(out)
        return out


def parse_profiles(data: dict[str, Any], source: str = "workers") -> WorkerProfiles:
    """Validate a profile mapping; errors name the key (``profiles.Engineer1.share …``)."""
    try:
        return WorkerProfiles.model_validate(data)
    except ValidationError as exc:
        parts = []
        for e in exc.errors():
            loc = ".".join(str(p) for p in e["loc"])
            parts.append(f"{loc}: {e['msg']}" if loc else e["msg"])
        raise ConfigError(f"{source}: " + "; ".join(parts)) from None


def read_profiles(path: str | Path) -> WorkerProfiles:
    """Read a worker-profile YAML file."""
    return parse_profiles(read_yaml_mapping(path, "no such worker-profile file"), str(path))
