"""The RL stage's target flags on hand-made tables: met, missed, and the headline group."""

from __future__ import annotations

import math

from heatfleet.tasks.rl import headline_group, targets


def table(agent_exposure: float, agent_success: float, time_ratio: float) -> tuple[dict, dict]:
    summary = {
        "agent": {"success": agent_success, "exposure": agent_exposure},
        "shortest": {"success": 1.0, "exposure": 4.0},
        "costmap": {"success": 1.0, "exposure": 1.8},
    }
    return summary, {"agent": {"time_vs_shortest": time_ratio}}


def test_all_targets_met() -> None:
    out = targets(*table(agent_exposure=1.5, agent_success=1.0, time_ratio=1.10))
    assert out["success"]["met"] and out["exposure_vs_a"]["value"] == 1.5 / 4.0
    assert out["exposure_below_b"]["met"] and out["time_vs_a"]["met"] and out["all_met"]


def test_each_missed_target_is_flagged_alone() -> None:
    cases = {
        "success": table(1.5, 0.95, 1.10),
        "exposure_vs_a": table(2.5, 1.0, 1.10),  # 0.625 of (a), and above (b) too
        "time_vs_a": table(1.5, 1.0, 1.20),
    }
    for name, tab in cases.items():
        out = targets(*tab)
        assert not out[name]["met"] and not out["all_met"], name
    out = targets(*cases["exposure_vs_a"])
    assert not out["exposure_below_b"]["met"] and out["success"]["met"]


def test_no_exposure_on_the_shortest_path_is_no_pass() -> None:
    summary, ratios = table(0.0, 1.0, 1.0)
    summary["shortest"]["exposure"] = 0.0
    out = targets(summary, ratios)
    assert math.isnan(out["exposure_vs_a"]["value"]) and not out["exposure_vs_a"]["met"]


def test_headline_group_prefers_held_out_layouts_with_100_workers() -> None:
    groups = ["held_out_runs/n050", "held_out_layouts/n050", "held_out_layouts/n100",
              "held_out_runs/n100"]  # fmt: skip
    assert headline_group(dict.fromkeys(groups)) == "held_out_layouts/n100"
    assert headline_group(dict.fromkeys(groups[:2])) == "held_out_layouts/n050"
    assert headline_group(dict.fromkeys(["held_out_runs/n030"])) == "held_out_runs/n030"
