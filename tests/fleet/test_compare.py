"""The fleet stage over a sweep's task seeds: variants, each job's exposure against its own
shortest path, mean ± spread, the command's table."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from heatfleet.cli import app
from heatfleet.errors import InputError
from heatfleet.fleet.compare import (
    collect_jobs,
    fleet_statistics,
    fleet_table,
    shared_overrides,
)


def _kpis(on_time: float, p0: float, exposure: float, completed: int) -> dict[str, object]:
    return {"on_time_rate": on_time, "by_priority": {"0": p0, "1": 1.0},
            "exposure_per_task": exposure, "completed": completed}  # fmt: skip


def write_job(folder: Path, overrides: list[str], rows: dict[str, dict[str, object]]) -> None:
    """A finished fleet job on the STAR factory: its Hydra files and KPIs per row."""
    (folder / ".hydra").mkdir(parents=True)
    config = {"fleet": {"urgency": {"follower": "shortest"}}}
    (folder / ".hydra" / "config.yaml").write_text(yaml.safe_dump(config))
    (folder / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides))
    ev = folder / "reports" / "fleet" / "evaluation.json"
    ev.parent.mkdir(parents=True)
    ev.write_text(json.dumps({"kpis": {"star_factory": rows}, "tasks": {}}))


def test_task_seeds_of_a_variant_give_mean_and_spread(tmp_path: Path) -> None:
    for seed, (a, b) in enumerate(((20.0, 8.0), (10.0, 6.0))):
        rows = {"shortest": _kpis(1.0, 1.0, a, 100), "costmap_urgent": _kpis(0.9, 0.8, b, 98)}
        write_job(
            tmp_path / f"{seed}", ["stage=fleet", "fleet.robots.count=3", f"seed={seed}"], rows
        )
    rows = {"shortest": _kpis(1.0, 1.0, 20.0, 100), "costmap_urgent": _kpis(1.0, 1.0, 5.0, 99)}
    write_job(tmp_path / "2", ["fleet.robots.count=3", "fleet.urgency.slack_s=60", "seed=0"], rows)
    jobs = collect_jobs(tmp_path)
    assert shared_overrides(jobs) == ["fleet.robots.count=3"]
    stats = fleet_statistics(jobs)
    assert list(stats) == ["default", "fleet.urgency.slack_s=60"]
    steered = stats["default"]["star_factory"]["costmap_urgent"]
    assert steered["exposure_vs_a"]["mean"] == pytest.approx((8 / 20 + 6 / 10) / 2)  # per job
    assert steered["on_time_p0"] == pytest.approx(
        {"mean": 0.8, "sd": 0.0, "min": 0.8, "max": 0.8, "n": 2}
    )
    assert steered["exposure_per_task"]["sd"] == pytest.approx(2**0.5)
    text = fleet_table(stats, "shortest", shared_overrides(jobs))
    assert "Every job: `fleet.robots.count=3`." in text
    assert "## default: star_factory (2 task seeds)" in text
    assert "| (b) average-heatmap cost map, urgent tasks by (a) | 0.900 ± 0.000" in text
    result = CliRunner().invoke(app, ["fleet", "compare", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "seeds.md").read_text() == text
    assert json.loads((tmp_path / "seeds.json").read_text()) == stats


def test_a_job_without_the_shortest_path_is_refused(tmp_path: Path) -> None:
    write_job(tmp_path / "0", ["seed=0"], {"costmap": _kpis(1.0, 1.0, 5.0, 99)})
    with pytest.raises(InputError, match="no shortest row"):
        fleet_statistics(collect_jobs(tmp_path))
