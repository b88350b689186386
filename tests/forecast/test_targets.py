"""The forecaster stage's target flags on hand-made results: met, missed, missing group."""

from __future__ import annotations

from heatfleet.config import compose, validate
from heatfleet.forecast.results import beats_persistence_by_group, headline_group, targets

F = validate(compose()).forecast  # graph layout: seed


def result(
    ba: float, f2: float, mse: list[float], recall: float = 0.9, precision: float = 0.7
) -> dict:
    return {
        "mse": mse,
        "mean_mse": sum(mse) / len(mse),
        "by_threshold": {
            "0.10": {"mean_balanced_accuracy": ba, "balanced_accuracy": [ba] * len(mse)},
            "0.15": {"mean_f2": f2, "f2": [f2] * len(mse)},
            "0.50": {"recall": [recall] + [0.0] * (len(mse) - 1), "precision": [precision] * 2},
        },
    }


PERSISTENCE = result(0.7, 0.5, [0.1, 0.2, 0.3, 0.4, 0.5, 0.6])


def test_targets_met_and_missed() -> None:
    good = {
        "star_factory/n100": {"stgnn": result(0.90, 0.80, [0.2] * 6), "persistence": PERSISTENCE}
    }
    out = targets(good, F)
    assert out["stgnn_group"] == "star_factory/n100"
    assert out["stgnn_ba_0.10"]["met"] and out["stgnn_f2_0.15"]["met"]
    assert out["beats_persistence_from_5s"] == {"stgnn": 1.0}
    bad = {
        "star_factory/n100": {"stgnn": result(0.85, 0.70, [0.9] * 6), "persistence": PERSISTENCE}
    }
    out = targets(bad, F)
    assert not out["stgnn_ba_0.10"]["met"] and not out["stgnn_f2_0.15"]["met"]
    assert out["beats_persistence_from_5s"] == {"stgnn": 0.0}
    assert out["stgnn_skill_vs_prior"] == {}  # no prior evaluated in the group


def test_one_second_quality_and_beating_both_references() -> None:
    prior = result(0.8, 0.6, [0.9] * 6)
    res = {
        "star_factory/n100": {
            "stgnn": result(0.9, 0.8, [0.55] * 6, recall=0.86, precision=0.6),
            "cnn": result(0.9, 0.8, [0.3, 0.1, 0.1, 0.1, 0.1, 0.1]),  # worse only before 5 s
            "cnn_calibrated": result(0.9, 0.8, [0.9] * 6),  # a calibrated twin is no model
            "layout_average": prior,
            "persistence": PERSISTENCE,
        },
        "star_factory/n100/at_door": {"stgnn": result(0.9, 0.8, [0.1] * 6)},
    }
    out = targets(res, F)
    assert out["stgnn_1s_at_0.50"]["recall"] == {"value": 0.86, "target": 0.85, "met": True}
    assert not out["stgnn_1s_at_0.50"]["precision"]["met"]
    beat = out["beat_references_from_5s"]
    assert beat["cnn"] == {"layout_average": True, "persistence": True}
    assert beat["stgnn"] == {"layout_average": True, "persistence": False} and not beat["all"]
    assert "cnn_calibrated" not in beat and "cnn_calibrated" not in out["beats_persistence_from_5s"]
    assert headline_group(res, "star_factory") == "star_factory/n100"  # not a cell subgroup


def test_skill_over_the_prior_targets_per_horizon() -> None:
    mse = [0.01] * 9 + [0.02] * 30 + [0.03]  # 40 horizons
    res = {
        "star_factory/n100": {
            "stgnn": result(0.9, 0.8, mse),
            "layout_average": result(0.8, 0.6, [0.04] * 40),
            "persistence": result(0.7, 0.5, [0.05] * 40),
        }
    }
    s = targets(res, F)["stgnn_skill_vs_prior"]
    assert {k: round(v["value"], 3) for k, v in s.items()} == {"1s": 0.75, "10s": 0.5, "40s": 0.25}
    assert all(v["met"] for v in s.values())


def test_share_of_groups_beating_persistence() -> None:
    res = {
        "star_factory/n100": {"stgnn": result(0.9, 0.8, [0.2] * 6), "persistence": PERSISTENCE},
        "held_out": {"stgnn": result(0.9, 0.8, [0.9] * 6), "persistence": PERSISTENCE},
        "real": {"cnn": result(0.9, 0.8, [0.2] * 6), "persistence": PERSISTENCE},
        "no_reference": {"stgnn": result(0.9, 0.8, [0.2] * 6)},
    }
    assert beats_persistence_by_group(res) == {
        "stgnn": {"star_factory/n100": True, "held_out": False},
        "cnn": {"real": True},
    }
    assert targets(res, F)["beats_persistence_from_5s"] == {"stgnn": 0.5, "cnn": 1.0}


def test_the_most_workers_of_the_graph_layout_is_the_target_group() -> None:
    res = {
        "star_factory/n050": {"stgnn": result(0.95, 0.9, [0.1] * 6)},
        "star_factory/n100": {"stgnn": result(0.80, 0.6, [0.1] * 6)},
        "held_out": {"stgnn": result(0.99, 0.99, [0.1] * 6)},
    }
    out = targets(res, F)
    assert out["stgnn_group"] == "star_factory/n100" and not out["stgnn_ba_0.10"]["met"]
    assert headline_group(res, "star_factory") == "star_factory/n100"


def test_a_missing_group_or_model_sets_no_target() -> None:
    assert "stgnn_group" not in targets({"held_out": {"cnn": result(0.9, 0.9, [0.1] * 6)}}, F)
    assert "stgnn_group" not in targets(
        {"star_factory/n100": {"cnn": result(0.9, 0.9, [0.1] * 6)}}, F
    )
    assert headline_group({"held_out": {}}, "star_factory") == "held_out"


def test_out_of_range_learned_models_against_the_history_mean() -> None:
    res = {
        "out_of_range": {
            "history_mean": result(0.80, 0.6, [0.3] * 6),
            "stgnn": result(0.85, 0.7, [0.2] * 6),  # better on both
            "cnn": result(0.75, 0.7, [0.2] * 6),  # lower MSE, worse BA
            "stgnn_calibrated": result(0.99, 0.9, [0.1] * 6),  # a twin: not a model
        }
    }
    out = targets(res, F)["out_of_range_vs_history_mean"]
    assert out == {
        "cnn": {"mse": True, "ba_0.10": False},
        "stgnn": {"mse": True, "ba_0.10": True},
        "any": True,
    }
