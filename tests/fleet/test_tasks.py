"""Logistic tasks: Poisson arrivals at the configured rate, type pairs and priorities respected,
CSV and Parquet round trips, bad task lists refused naming the file, row and task."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from heatfleet.config import FleetTasksConfig, compose, validate
from heatfleet.errors import ConfigError, InputError
from heatfleet.fleet.tasks import (
    Task,
    check_tasks,
    generate_tasks,
    read_tasks,
    write_tasks,
)

STATIONS = {"A1": 1, "A2": 1, "B1": 2, "B2": 2, "C1": 3}


def _stream(rate: float, pairs: list, weights: list, due: list) -> FleetTasksConfig:
    return FleetTasksConfig(rate_per_h=rate, pairs=pairs, priority_weights=weights, due_s=due)


STREAM = _stream(60.0, [[1, 2], [2, 3]], [1.0, 3.0], [300.0, 900.0])


def test_arrivals_follow_the_rate_pairs_and_priorities() -> None:
    tasks = generate_tasks(STATIONS, STREAM, 200 * 3600.0, seed=0)  # 200 h: ~12 000 tasks
    n = len(tasks)
    assert abs(n - 12_000) < 4 * np.sqrt(12_000)  # Poisson count within 4 sigma
    gaps = np.diff([0.0] + [t.release_s for t in tasks])
    assert np.mean(gaps) == pytest.approx(60.0, rel=0.03)  # exponential, mean 3600 / rate
    assert np.std(gaps) == pytest.approx(60.0, rel=0.05)
    pairs = {(STATIONS[t.origin], STATIONS[t.destination]) for t in tasks}
    assert pairs == {(1, 2), (2, 3)}
    share = np.mean([t.priority == 0 for t in tasks])
    assert share == pytest.approx(0.25, abs=0.02)
    for t in tasks:
        assert t.due_s == pytest.approx(t.release_s + STREAM.due_s[t.priority], abs=2e-3)
    assert len({t.task_id for t in tasks}) == n
    assert (
        generate_tasks(STATIONS, STREAM, 3600.0, seed=0)
        == tasks[: len(generate_tasks(STATIONS, STREAM, 3600.0, seed=0))]
    )


def test_same_type_pairs_never_join_a_station_to_itself() -> None:
    stream = _stream(120.0, [[1, 1]], [1.0], [600.0])
    tasks = generate_tasks(STATIONS, stream, 10 * 3600.0, seed=1)
    assert tasks and all(t.origin != t.destination for t in tasks)
    with pytest.raises(InputError, match="needs two stations of type 3"):
        generate_tasks(STATIONS, _stream(1.0, [[3, 3]], [1.0], [1.0]), 10.0, 0)
    with pytest.raises(InputError, match="station type 7 is not in the layout"):
        generate_tasks(STATIONS, _stream(1.0, [[1, 7]], [1.0], [1.0]), 10.0, 0)


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_task_lists_round_trip(tmp_path: Path, suffix: str) -> None:
    tasks = generate_tasks(STATIONS, STREAM, 4 * 3600.0, seed=2)
    path = tmp_path / f"tasks{suffix}"
    write_tasks(path, tasks[::-1])  # written sorted by release
    assert read_tasks(path) == tasks
    before = path.read_bytes()
    write_tasks(path, tasks)
    assert path.read_bytes() == before  # deterministic bytes


def _csv(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "tasks.csv"
    path.write_text("task_id,release_s,origin,destination,priority,due_s\n" + body)
    return path


def test_bad_task_lists_name_the_line(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"tasks.csv:3: release_s must be a number, got 'soon'"):
        read_tasks(_csv(tmp_path, "T1,0,A1,B1,0,60\nT2,soon,A1,B1,0,60\n"))
    with pytest.raises(InputError, match=r"tasks.csv:2: destination is empty"):
        read_tasks(_csv(tmp_path, "T1,0,A1,,0,60\n"))
    with pytest.raises(InputError, match=r"tasks.csv:3: task id 'T1' appears twice"):
        read_tasks(_csv(tmp_path, "T1,0,A1,B1,0,60\nT1,5,A1,B1,0,60\n"))
    with pytest.raises(InputError, match=r"tasks.csv:2: priority must be a finite number >= 0"):
        read_tasks(_csv(tmp_path, "T1,0,A1,B1,-1,60\n"))
    bad = tmp_path / "short.csv"
    bad.write_text("task_id,origin\nT1,A1\n")
    with pytest.raises(InputError, match=r"short.csv:1: missing column\(s\)"):
        read_tasks(bad)
    with pytest.raises(InputError, match="a .csv or .parquet file"):
        write_tasks(tmp_path / "tasks.txt", [])


def test_tasks_naming_unknown_stations_are_refused() -> None:
    ok = Task("T1", 0.0, "A1", "B1", 0, 60.0)
    check_tasks([ok], STATIONS, "tasks.csv")
    with pytest.raises(
        InputError, match=r"tasks.csv: task 'T2': destination 'Z9' is not a working station"
    ):
        check_tasks([ok, Task("T2", 1.0, "A1", "Z9", 0, 60.0)], STATIONS, "tasks.csv")
    with pytest.raises(InputError, match="origin and destination are both 'A1'"):
        check_tasks([Task("T3", 1.0, "A1", "A1", 0, 60.0)], STATIONS, "tasks.csv")
    with pytest.raises(InputError, match="before its release"):
        check_tasks([Task("T4", 100.0, "A1", "B1", 0, 60.0)], STATIONS, "tasks.csv")


def test_a_stream_with_bad_parameters_is_refused_naming_the_key() -> None:
    params = compose()
    params["fleet"]["tasks"]["rate_per_h"] = 0
    with pytest.raises(ConfigError, match="fleet.tasks.rate_per_h must be > 0"):
        validate(params)
    params = compose()
    params["fleet"]["tasks"]["due_s"] = [60.0]
    with pytest.raises(ConfigError, match="fleet.tasks: priority_weights and due_s need one value"):
        validate(params)


def test_cli_generates_and_checks_task_lists(tmp_path: Path) -> None:
    import json

    from typer.testing import CliRunner

    from heatfleet.cli import app

    layout = tmp_path / "toy"
    layout.mkdir()
    stations = [{"name": n, "kind": "station", "station_type": t} for n, t in STATIONS.items()]
    stations.append({"name": "coffee1", "kind": "coffee", "station_type": 0})
    (layout / "stations.json").write_text(json.dumps(stations))
    out = tmp_path / "tasks.csv"
    cli = CliRunner()
    args = ["fleet", "tasks", str(layout), "--out", str(out), "--duration", "3600"]
    res = cli.invoke(app, [*args, "fleet.tasks.pairs=[[1,2],[2,3]]"])
    assert res.exit_code == 0, res.output
    assert len(read_tasks(out)) > 20
    res = cli.invoke(app, ["fleet", "check-tasks", str(layout), str(out)])
    assert res.exit_code == 0 and "ok for layout toy" in res.output
    bad = _csv(tmp_path, "T1,0,A1,coffee1,0,60\n")  # a coffee machine is no working station
    res = cli.invoke(app, ["fleet", "check-tasks", str(layout), str(bad)])
    assert res.exit_code == 2 and "task 'T1': destination 'coffee1'" in res.output
    res = cli.invoke(app, args)  # the default pairs name types 4-8, which toy lacks
    assert res.exit_code == 2 and "station type 4 is not in the layout" in res.output


def test_task_lists_and_kpis_as_dataframes() -> None:
    import pandas as pd

    from heatfleet.fleet.kpis import kpis_frame
    from heatfleet.fleet.tasks import Task, tasks_frame, tasks_from_frame

    tasks = [Task("b", 20.0, "WS1A", "WS2A", 1, 300.0), Task("a", 10.0, "WS2A", "WS1A", 0, 200.0)]
    df = tasks_frame(tasks)
    assert list(df["task_id"]) == ["a", "b"] and df["priority"].dtype.kind == "i"
    assert tasks_from_frame(df) == sorted(tasks, key=lambda t: t.release_s)
    bad = df.copy()
    bad.loc[1, "due_s"] = -5.0
    with pytest.raises(InputError, match=r"plan.csv:row 1: due_s must be a finite number >= 0"):
        tasks_from_frame(bad, "plan.csv")
    with pytest.raises(InputError, match=r"missing column\(s\) \['due_s'\]"):
        tasks_from_frame(df.drop(columns="due_s"))
    k = {"completed": 3, "on_time_rate": 0.5, "by_priority": {"0": 1.0, "1": None}}
    frame = kpis_frame({"star_factory": {"agent": k, "shortest": {**k, "completed": 4}}})
    assert frame.loc[("star_factory", "shortest"), "completed"] == 4
    assert frame.loc[("star_factory", "agent"), "on_time_rate_p0"] == 1.0
    assert pd.isna(frame.loc[("star_factory", "agent"), "on_time_rate_p1"])
