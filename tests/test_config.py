"""Config: conf/ composes for every profile, params.yaml is its composition, errors name keys."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

from heatfleet.config import compose, flatten, load_params, validate
from heatfleet.errors import ConfigError
from tests.conftest import REPO


def test_committed_params_equal_the_composition_of_conf() -> None:
    committed = yaml.safe_load((REPO / "params.yaml").read_text())
    assert committed == compose([], REPO), (
        "params.yaml is stale: run `heatfleet config write-params`"
    )


@pytest.mark.parametrize("profile", ["tiny", "small", "full"])
def test_every_profile_composes_and_validates(profile: str) -> None:
    cfg = compose([f"profile={profile}"], REPO)
    assert cfg["profile_name"] == profile
    validate(cfg)


def test_profiles_differ_where_they_should() -> None:
    tiny = compose(["profile=tiny"], REPO)
    full = compose(["profile=full"], REPO)
    assert tiny["detections"]["use"] == ["zara1"] and tiny["detections"]["max_seconds"] == 120
    assert full["layout"]["star_factory"]["cell_m"] == 1.0 and full["layout"]["count"] >= 200
    assert tiny["layout"]["count"] == 2


def test_out_of_range_value_names_the_dotted_key() -> None:
    with pytest.raises(ConfigError, match=r"heatmap\.human_radius_m must be > 0, got -1"):
        compose(["heatmap.human_radius_m=-1"], REPO)


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (("seed",), "zero", "seed must be an integer, got 'zero'"),
        (("seed",), -3, "seed must be >= 0, got -3"),
        (("layout", "star_factory", "cell_m"), 0, "layout.star_factory.cell_m must be > 0, got 0"),
        (
            ("layout", "star_factory", "bounds"),
            [1, 2, 3],
            "layout.star_factory.bounds must have at least 4",
        ),
        (("layout", "generator", "symmetry"), 3, "layout.generator.symmetry must be one of"),
        (("layout", "generator", "n"), 7, "layout.generator.n must be <= 4, got 7"),
        (("layout", "count"), -1, "layout.count must be >= 0, got -1"),
        (
            ("detections", "scenes", "eth", "format"),
            "mp4",
            "detections.scenes.eth.format must be one of",
        ),
        (("detections", "scenes", "eth", "frame_period_s"), -0.1, "frame_period_s must be > 0"),
        (("heatmap", "frame_rate_hz"), 5.0, "heatmap.frame_rate_hz must be <= 1, got 5.0"),
        (("profile_name",), "huge", "profile_name must be one of"),
        (("tracking", "experiment"), 3, "tracking.experiment must be a string, got 3"),
        (("sim", "dt"), 0.3, r"sim\.dt: must divide one second \(0.05, .*\), got 0.3"),
        (("sim", "dt"), 2.0, r"sim\.dt must be <= 1, got 2.0"),
        (("sim", "arrive_tol"), 0, r"sim\.arrive_tol must be > 0, got 0"),
        (("sim", "stuck_after_s"), -5.0, r"sim\.stuck_after_s must be > 0, got -5.0"),
        (("sim", "direct_dist"), -1.0, r"sim\.direct_dist must be >= 0, got -1.0"),
        (("sim", "max_neighbors"), 40, r"sim\.max_neighbors must be <= 32, got 40"),
        (("sim", "queue_join_dist"), "far", r"sim\.queue_join_dist must be a number"),
        (("rl", "env", "horizons"), [3], r"env.horizons \[3\] are not among beliefs.horizons"),
        (("rl", "env", "horizons"), [5, 2], "env.horizons must be increasing seconds >= 1"),
        (("rl", "env", "history_s"), -1, r"rl\.env\.history_s must be >= 0, got -1"),
        (
            ("forecast", "pattern", "radius"),
            4,
            "pattern: a key of 2 frames of radius 4 .* 166 bits",
        ),
    ],
)
def test_bad_values_are_reported_with_their_key(path: tuple, value: object, message: str) -> None:
    cfg = copy.deepcopy(compose([], REPO))
    node = cfg
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    with pytest.raises(ConfigError, match=message):
        validate(cfg)


def test_unknown_and_missing_keys() -> None:
    cfg = copy.deepcopy(compose([], REPO))
    cfg["heatmap"]["radius"] = 1.0
    with pytest.raises(ConfigError, match="heatmap.radius is not a known key"):
        validate(cfg)
    cfg = copy.deepcopy(compose([], REPO))
    del cfg["tracking"]
    with pytest.raises(ConfigError, match="tracking is required"):
        validate(cfg)


def test_use_must_name_a_scene() -> None:
    with pytest.raises(ConfigError, match="detections.use names 'nowhere'"):
        compose(["detections.use=[nowhere]"], REPO)


def test_bad_override_and_bad_params_file(tmp_path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ConfigError, match="profile/huge"):
        compose(["profile=huge"], REPO)
    (tmp_path / "params.yaml").write_text("seed: [1\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_params(tmp_path / "params.yaml")
    with pytest.raises(ConfigError, match="not found"):
        load_params(tmp_path / "none.yaml")


def test_flatten_makes_dotted_keys() -> None:
    assert flatten({"a": {"b": 1, "c": {"d": [1, 2]}}, "e": None}) == {
        "a.b": 1,
        "a.c.d": [1, 2],
        "e": None,
    }


def test_a_cached_composition_is_hydras_and_skips_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import heatfleet.config as config
    from heatfleet.cli._common import compose_cached

    monkeypatch.setenv("HEATFLEET_CACHE", str(tmp_path))
    assert compose_cached(["sim.dt=0.5"]) == compose(["sim.dt=0.5"])
    (entry,) = (tmp_path / "config").glob("*.json")

    def no_hydra(overrides: list[str] | None = None, root: Path | None = None) -> dict:
        raise AssertionError("composed again")

    with monkeypatch.context() as m:
        m.setattr(config, "compose", no_hydra)
        assert compose_cached(["sim.dt=0.5"])["sim"]["dt"] == 0.5
        with pytest.raises(AssertionError, match="composed again"):
            compose_cached(["sim.dt=0.25"])  # other overrides: another entry
    entry.write_text("{not json")
    assert compose_cached(["sim.dt=0.5"]) == compose(["sim.dt=0.5"])  # rebuilt
