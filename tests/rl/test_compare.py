"""The RL stage over a sweep's training seeds: variants, mean ± spread, the same episodes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from heatfleet.errors import InputError
from heatfleet.rl.compare import collect_jobs, seed_statistics, seeds_table
from heatfleet.sweep_jobs import variant

GROUP = "held_out_layouts/n100"


def write_job(folder: Path, overrides: list[str], agent_exposure: float, a_exposure: float) -> None:
    """A finished rl job: its Hydra files and an evaluation with the agent and baseline (a)."""
    (folder / ".hydra").mkdir(parents=True)
    (folder / ".hydra" / "config.yaml").write_text(yaml.safe_dump({"rl": {"env": {}}}))
    (folder / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides))
    ev = folder / "reports" / "rl" / "evaluation.json"
    ev.parent.mkdir(parents=True)
    summary = {
        "agent": {"success": 1.0, "exposure": agent_exposure, "time_s": 60.0},
        "shortest": {"success": 1.0, "exposure": a_exposure, "time_s": 50.0},
    }
    ratios = {"agent": {"time_vs_shortest": 1.2}, "shortest": {"time_vs_shortest": 1.0}}
    ev.write_text(json.dumps({"summary": {GROUP: summary}, "ratios": {GROUP: ratios}}))


def test_seeds_of_a_variant_give_mean_and_spread(tmp_path: Path) -> None:
    for k, exposure in enumerate((1.0, 2.0, 4.0)):
        write_job(tmp_path / f"{k}", [f"seed={k}"], exposure, 9.0)
    write_job(tmp_path / "3", ["stage=rl", "rl.env.history_s=0", "seed=0"], 3.0, 9.0)
    jobs = collect_jobs(tmp_path)
    assert [variant(j) for j in jobs] == ["default"] * 3 + ["rl.env.history_s=0"]
    stats = seed_statistics(jobs)
    agent = stats["default"][GROUP]["agent"]["exposure"]
    assert agent == pytest.approx(
        {"mean": 7 / 3, "sd": (((1 - 7 / 3) ** 2 + (2 - 7 / 3) ** 2 + (4 - 7 / 3) ** 2) / 2) ** 0.5,
         "min": 1.0, "max": 4.0, "n": 3}
    )  # fmt: skip
    assert stats["rl.env.history_s=0"][GROUP]["agent"]["exposure"]["n"] == 1
    text = seeds_table(stats)
    assert "## default: held_out_layouts/n100 (3 seeds)" in text
    same = "± 0.000 [1.000 – 1.000]"
    assert f"| RL agent (Double DQN) | 1.000 {same} | 2.333 ± 1.528 [1.000 – 4.000] |" in text
    assert "| (a) shortest path, obstacles only | 1.000 | 9.000 | 1.000 |" in text
    assert text.index("RL agent (Double DQN)") < text.index("(a) shortest path")  # follower order


def test_seeds_that_played_other_episodes_are_refused(tmp_path: Path) -> None:
    write_job(tmp_path / "0", ["seed=0"], 1.0, 9.0)
    write_job(tmp_path / "1", ["seed=1"], 2.0, 8.0)  # baseline (a) differs: other episodes
    with pytest.raises(InputError, match="shortest: its baseline differs from 0's"):
        seed_statistics(collect_jobs(tmp_path))
    with pytest.raises(InputError, match="no finished rl job"):
        collect_jobs(tmp_path / "0" / ".hydra")


def test_the_command_writes_the_table_and_its_numbers(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from heatfleet.cli import app

    for k in range(2):
        write_job(tmp_path / f"{k}", [f"seed={k}"], 1.0 + k, 9.0)
    result = CliRunner().invoke(app, ["rl", "compare", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "2 job(s), 1 variant(s)" in result.output
    assert "(2 seeds)" in (tmp_path / "seeds.md").read_text()
    numbers = json.loads((tmp_path / "seeds.json").read_text())
    assert numbers["default"][GROUP]["agent"]["exposure"]["mean"] == 1.5


def test_variants_on_the_same_episodes_give_one_ablation_table(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from heatfleet.cli import app

    for k in range(2):
        write_job(tmp_path / "a" / f"{k}", [f"seed={k}"], 1.0 + k, 9.0)
        b = [f"seed={k}", "rl.env.forecast=none", "rl.env.reward.entry=0"]  # entry reads layers
        write_job(tmp_path / "b" / f"{k}", b, 3.0, 9.0)
    out = tmp_path / "ablation.md"
    result = CliRunner().invoke(app, ["rl", "compare", str(tmp_path / "a"), str(tmp_path / "b"),
                                      "--out", str(out)])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "4 job(s), 2 variant(s); ablation table first" in result.output
    text = out.read_text()
    assert text.startswith("# RL follower ablations")
    # the default agent's mean exposure 1.5 against the no-forecast agent's 3.0
    assert "| default | RL agent (Double DQN) | 2 | " in text and " | 0.500 |" in text
    none = "| rl.env.forecast=none rl.env.reward.entry=0 | RL agent (Double DQN) | 2 |"
    assert none in text and " | 1.000 |" in text
    assert (
        "| (baseline) | (a) shortest path, obstacles only | - | 1.000 | 9.000 | 1.000 | 3.000 |"
        in text
    )


def test_variants_on_other_episodes_get_no_ablation_table(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from heatfleet.cli import app

    write_job(tmp_path / "0", ["seed=0"], 1.0, 9.0)
    write_job(tmp_path / "1", ["seed=0", "rl.env.horizons=[2]"], 1.0, 8.0)
    result = CliRunner().invoke(app, ["rl", "compare", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "no ablation table" in result.output
    text = (tmp_path / "seeds.md").read_text()
    assert "ablations" not in text and "No ablation table" in text
