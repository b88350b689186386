"""Skill over the occupancy prior and persistence: reference values on crafted metrics."""

from __future__ import annotations

import math

import pytest

from heatfleet.forecast import skill


def _metrics(mse: list[float], ba: list[float], f2: list[float]) -> dict:
    return {
        "mse": mse,
        "by_threshold": {"0.10": {"balanced_accuracy": ba}, "0.15": {"f2": f2}},
    }


PRIOR = _metrics([0.04, 0.04, 0.04], [0.8, 0.8, 0.8], [0.5, 0.5, 0.5])
PERSIST = _metrics([0.01, 0.05, 0.08], [0.9, 0.78, 0.7], [0.7, 0.55, 0.45])
MODEL = _metrics([0.01, 0.03, 0.032], [0.92, 0.84, 0.81], [0.72, 0.6, 0.52])


def test_skill_is_one_minus_the_mse_ratio_and_the_gains_are_differences() -> None:
    s = skill.skill(MODEL, PRIOR)
    assert s["mse"] == pytest.approx([0.75, 0.25, 0.2])
    assert s["ba_0.10"] == pytest.approx([0.12, 0.04, 0.01])
    assert s["f2_0.15"] == pytest.approx([0.22, 0.1, 0.02])
    assert skill.skill(PRIOR, PRIOR)["mse"] == [0.0, 0.0, 0.0]  # no better than itself
    worse = skill.skill(PERSIST, PRIOR)["mse"]
    assert worse[2] == pytest.approx(-1.0)  # twice the prior's error
    zero = _metrics([0.0, 0.0, 0.0], [0.5] * 3, [0.0] * 3)
    assert all(math.isnan(v) for v in skill.skill(MODEL, zero)["mse"])


def test_skills_per_group_and_reference_leave_the_reference_out() -> None:
    results = {
        "star/n100": {"layout_average": PRIOR, "persistence": PERSIST, "stgnn": MODEL},
        "held_out": {"persistence": PERSIST, "stgnn": MODEL},  # no prior on held-out layouts
    }
    out = skill.skills(results)
    assert set(out["star/n100"]) == {"layout_average", "persistence"}
    assert set(out["star/n100"]["layout_average"]) == {"persistence", "stgnn"}
    assert set(out["held_out"]) == {"persistence"}
    assert out["held_out"]["persistence"]["stgnn"]["mse"] == pytest.approx([0.0, 0.4, 0.6])


def test_targets_headline_and_table() -> None:
    by_ref = skill.skills({"g": {"layout_average": PRIOR, "stgnn": MODEL}})["g"]
    # horizons of 3 s reach only the 1-s target: 0.75 >= 0.6
    assert skill.targets(by_ref, "stgnn") == {"1s": {"value": 0.75, "target": 0.6, "met": True}}
    assert skill.targets(by_ref, "cnn") == {}
    assert skill.headline(by_ref) == {"stgnn": {"vs_layout_average_1s": 0.75}}
    text = skill.table(by_ref, "g")
    assert "| stgnn | 0.750 | – | – | – | – | – | 0.057 | 0.113 |" in text
