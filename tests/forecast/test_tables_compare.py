"""STAR's tables beside ours, and tables over a sweep's jobs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from heatfleet.errors import InputError
from heatfleet.forecast import tables
from heatfleet.forecast.compare import collect_jobs, compare_tables
from heatfleet.forecast.metrics import ALL_THRESHOLDS, MetricAccumulator


def fake_metrics(seed: int, p: int = 40) -> dict:
    rng = np.random.default_rng(seed)
    acc = MetricAccumulator(p, ALL_THRESHOLDS)
    acc.add(rng.random((3, p, 50)), rng.random((3, p, 50)) < 0.2)
    return acc.result()


def test_tables_show_the_seeds_figures_beside_ours() -> None:
    m = fake_metrics(0)
    t1 = tables.table1({50: {"rollout": m, "direct": None}, 100: {"rollout": None}})
    assert "(STAR / rollout / direct)" in t1 and "0.566 / " in t1
    assert "| 100 | 0.2 | 0.576 / – / – |" in t1
    # STAR's Table 1 RMSE is that of the thresholded prediction: sqrt(1 - accuracy)
    acc = np.asarray(m["by_threshold"]["0.20"]["accuracy"])
    assert f"0.566 / {np.mean(np.sqrt(1 - acc)):.3f} / – |" in t1.splitlines()[2]
    t3 = tables.table23({"rollout": m, "direct": fake_metrics(1, 60)}, 100)
    direct = fake_metrics(1, 60)
    assert f"| 1 | 0.123 / {m['rmse'][0]:.3f} / {direct['rmse'][0]:.3f} |" in t3
    assert f"| 60 | 0.865 / – / {direct['rmse'][59]:.3f} |" in t3  # past the 40-s horizon
    assert f"| 5 | – / {m['rmse'][4]:.3f} / " in t3  # a row STAR does not report
    t4 = tables.table4(m, None)
    assert "| learnable | 0.10 | 0.858 / " in t4 and "| unweighted | MSE | 0.4501 / – |" in t4
    t5 = tables.table5({("wall",): m, tables.feature_key(["wall", "coffee"]): m})
    assert f"| Wall | 0.4149 / {m['mean_mse']:.4f} |" in t5 and "| None | 0.4219 / – |" in t5
    assert f"| Coffee + Wall | 0.4145 / {m['mean_mse']:.4f} |" in t5
    t6 = tables.table6({(): m})
    ba10 = np.nanmean(m["by_threshold"]["0.10"]["balanced_accuracy"][:10])
    assert f"0.882 / {ba10:.3f}" in t6
    assert tables.fmt(float("nan")) == "–" and tables.feature_key(["wall", "workbench"]) == (
        "workbench",
        "wall",
    )


def write_job(folder: Path, overrides: list[str], features: list[str], workers, seed: int) -> None:
    (folder / ".hydra").mkdir(parents=True)
    forecast = {"graph_layout": "star_factory", "features": features, "workers": workers}
    (folder / ".hydra" / "config.yaml").write_text(yaml.safe_dump({"forecast": forecast}))
    (folder / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides))
    ev = folder / "reports" / "forecast" / "evaluation.json"
    ev.parent.mkdir(parents=True)
    n = workers[0] if workers else 100
    results = {
        f"star_factory/n{n:03d}": {"stgnn": fake_metrics(seed), "cnn": fake_metrics(seed + 9)}
    }
    ev.write_text(json.dumps(results))


def test_compare_collects_a_sweep(tmp_path: Path) -> None:
    write_job(tmp_path / "0", ["forecast.features=[]"], [], None, 1)
    write_job(tmp_path / "1", ["forecast.features=[wall]"], ["wall"], None, 2)
    write_job(tmp_path / "2", ["forecast.workers=[50]"], ["wall", "coffee", "workbench"], [50], 3)
    jobs = collect_jobs(tmp_path)
    assert [j.label for j in jobs] == [
        "forecast.features=[]",
        "forecast.features=[wall]",
        "forecast.workers=[50]",
    ]
    text = compare_tables(jobs)
    assert (
        f"| None | 0.4219 / {jobs[0].results['star_factory/n100']['stgnn']['mean_mse']:.4f} |"
        in text
    )
    cnn50 = jobs[2].results["star_factory/n050"]["cnn"]
    assert f"| 1 | 0.080 / {cnn50['rmse'][0]:.3f} |" in text
    with pytest.raises(InputError, match="no finished forecaster job"):
        collect_jobs(tmp_path / "0" / ".hydra")
