"""The one split: roles by seed and layout, disjoint seed lists, the config's cross-checks."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from heatfleet.config import compose, validate
from heatfleet.errors import ConfigError
from heatfleet.split import Split


@dataclass(frozen=True)
class Key:
    layout_id: str
    seed: int


SPLIT = Split((0,), (1,), (2, 3), ("held",))


@pytest.mark.parametrize(
    ("layout", "seed", "role"),
    [
        ("a", 0, "train"),
        ("a", 1, "val"),
        ("a", 2, "test"),
        ("a", 3, "test"),
        ("held", 0, "prep"),
        ("held", 1, "prep"),
        ("held", 2, "test"),
        ("a", 9, None),
        ("held", 9, None),
    ],
)
def test_roles(layout: str, seed: int, role: str | None) -> None:
    assert SPLIT.role(Key(layout, seed)) == role


def test_only_training_and_preparation_runs_plan() -> None:
    runs = [Key(k, s) for k in ("a", "held") for s in range(5)]
    planned = [r for r in runs if SPLIT.planning_input(r)]
    assert planned == [Key("a", 0), Key("held", 0), Key("held", 1)]
    assert SPLIT.select(runs, "test") == [Key("a", 2), Key("a", 3), Key("held", 2), Key("held", 3)]


def test_seed_lists_are_disjoint() -> None:
    with pytest.raises(ValueError, match=r"seeds \[1\] are in both train_seeds and test_seeds"):
        Split((0, 1), (4,), (1,))


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("split.val_seeds=[0]", "seeds [0] are in both train_seeds and val_seeds"),
        ("sim.seeds=[0,1,2,5]", "sim.seeds [5] have no role in split"),
        ("fleet.run.seed=0", "fleet.run.seed 0 must be in split.test_seeds"),
    ],
)
def test_config_refuses_a_split_that_leaks_or_leaves_runs_without_role(
    override: str, message: str
) -> None:
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
        validate(compose([override]))


def test_every_profile_composes_a_valid_split() -> None:
    for profile in ("tiny", "small", "full"):
        cfg = validate(compose([f"profile={profile}"]))
        assert cfg.fleet.run.seed in cfg.split.test_seeds
