"""Layout objects built from the validated config, shared by the layout stages."""

from __future__ import annotations

from heatfleet.config import HeatfleetConfig
from heatfleet.layout.constraints import Constraints
from heatfleet.layout.generate import GeneratorParams
from heatfleet.layout.picture import Palette


def palette(cfg: HeatfleetConfig) -> Palette:
    """The layout palette of ``layout.palette``."""
    return Palette.from_mapping(cfg.layout.palette)


def generator_params(cfg: HeatfleetConfig) -> GeneratorParams:
    """``layout.generator`` as generator parameters."""
    return GeneratorParams(**cfg.layout.generator.model_dump())


def constraints(cfg: HeatfleetConfig) -> Constraints:
    """``layout.constraints`` as constraints."""
    c = cfg.layout.constraints
    return Constraints(
        stations_per_type=(c.stations_per_type[0], c.stations_per_type[1]),
        coffee_machines=(c.coffee_machines[0], c.coffee_machines[1]),
        min_free_share=c.min_free_share,
        worker_radius_m=c.worker_radius_m,
    )
