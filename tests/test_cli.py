"""The heatfleet CLI: every command's --help, happy paths and exit code 2 on bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from heatfleet.cli import app
from heatfleet.heatmap.parquet import HeatmapFile, write_heatmaps
from tests.conftest import DATA, random_run

runner = CliRunner()
ROOT = Path(__file__).resolve().parents[1]
STAR_XML = Path(__file__).resolve().parents[1] / "data/external/layouts/seed_factory_objects.xml"
ZARA = Path(__file__).resolve().parents[1] / "data/external/trajectories/zara1/crowds_zara01.txt"


@pytest.mark.parametrize(
    "args",
    [
        [],
        ["heatmap"],
        ["heatmap", "convert"],
        ["heatmap", "from-detections"],
        ["heatmap", "render"],
        ["layout"],
        ["layout", "show"],
        ["config"],
        ["config", "show"],
        ["config", "write-params"],
        ["forecast"],
        ["forecast", "predict"],
        ["forecast", "compare"],
        ["wfc"],
        ["simulate"],
        ["sim", "render"],
        ["plan", "field"],
        ["plan", "path"],
        ["rl", "evaluate"],
        ["rl", "render"],
        ["rl", "compare"],
        ["fleet", "tasks"],
        ["fleet", "run"],
        ["fleet", "compare"],
    ],
)
def test_help_everywhere(args: list[str]) -> None:
    result = runner.invoke(app, [*args, "--help"])
    assert result.exit_code == 0, result.output
    assert "Usage" in result.output


def test_version_is_the_installed_distributions() -> None:
    from importlib.metadata import version

    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0 and result.output == f"heatfleet {version('heatfleet')}\n"


def test_convert_both_ways(tmp_path: Path) -> None:
    meta, frames = random_run()
    write_heatmaps(tmp_path / "run.parquet", meta, frames)
    r = runner.invoke(
        app, ["heatmap", "convert", str(tmp_path / "run.parquet"), str(tmp_path / "raw")]
    )
    assert r.exit_code == 0, r.output
    r = runner.invoke(
        app, ["heatmap", "convert", str(tmp_path / "raw"), str(tmp_path / "back.parquet")]
    )
    assert r.exit_code == 0, r.output
    assert np.array_equal(HeatmapFile(tmp_path / "back.parquet").to_dense(), frames)


def test_convert_seed_log_with_grid_option(tmp_path: Path) -> None:
    raw = tmp_path / "seedlog"
    raw.mkdir()
    (raw / "heatmap_000000.txt").write_bytes((DATA / "star_figure5.txt").read_bytes())
    r = runner.invoke(
        app,
        [
            "heatmap",
            "convert",
            str(raw),
            str(tmp_path / "o" / "h.parquet"),
            "--grid",
            "0,0,0.8,5,5",
        ],
    )
    assert r.exit_code == 0, r.output
    assert (tmp_path / "o" / "objects.parquet").is_file()
    r = runner.invoke(
        app, ["heatmap", "convert", str(tmp_path / "o" / "h.parquet"), str(tmp_path / "r2")]
    )
    assert (tmp_path / "r2" / "heatmap_000000.txt").read_bytes() == (
        DATA / "star_figure5.txt"
    ).read_bytes()


def test_bad_input_exits_2_with_one_line(tmp_path: Path) -> None:
    raw = tmp_path / "bad"
    raw.mkdir()
    (raw / "heatmap_000000.txt").write_text("0\n" * 3 + "-2\n" + "0\n" * 21)
    r = runner.invoke(
        app, ["heatmap", "convert", str(raw), str(tmp_path / "h.parquet"), "--grid", "0,0,0.8,5,5"]
    )
    assert r.exit_code == 2
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and "heatmap_000000.txt:4:" in lines[0]
    assert not (tmp_path / "h.parquet").exists()
    r = runner.invoke(
        app, ["heatmap", "convert", str(raw), str(tmp_path / "h.parquet"), "--grid", "1,2"]
    )
    assert r.exit_code == 2 and "--grid" in r.output
    r = runner.invoke(app, ["heatmap", "render", str(tmp_path / "nope.parquet"), "--out", "x.png"])
    assert r.exit_code == 2 and "no such heatmap file" in r.output


def test_from_detections_and_render(external: Path, tmp_path: Path) -> None:
    out = tmp_path / "zara.parquet"
    r = runner.invoke(
        app,
        [
            "heatmap",
            "from-detections",
            str(ZARA),
            "--format",
            "eth-ucy",
            "--frame-period",
            "0.04",
            "--cell",
            "0.5",
            "--out",
            str(out),
        ],
    )
    assert r.exit_code == 0, r.output
    assert "361 s" in r.output
    for name, extra in (("avg.png", []), ("frame.png", ["--t", "30"]), ("anim.gif", ["--t1", "5"])):
        r = runner.invoke(
            app, ["heatmap", "render", str(out), "--out", str(tmp_path / name), *extra]
        )
        assert r.exit_code == 0, r.output
        assert (tmp_path / name).stat().st_size > 1000
    r = runner.invoke(
        app, ["heatmap", "render", str(out), "--out", str(tmp_path / "x.png"), "--t", "999"]
    )
    assert r.exit_code == 2 and "not a frame time" in r.output
    r = runner.invoke(
        app,
        [
            "heatmap",
            "from-detections",
            str(ZARA),
            "--format",
            "eth-ucy",
            "--out",
            str(tmp_path / "y.parquet"),
        ],
    )
    assert r.exit_code == 2 and "needs a frame period" in r.output


def test_layout_show(external: Path, tmp_path: Path) -> None:
    r = runner.invoke(
        app,
        [
            "layout",
            "show",
            str(STAR_XML),
            "--out",
            str(tmp_path / "seed.png"),
            "--bounds",
            "-50,-50,50,50",
        ],
    )
    assert r.exit_code == 0, r.output
    assert "grid 100×100" in r.output and (tmp_path / "seed.png").stat().st_size > 10_000
    bad = tmp_path / "bad.xml"
    bad.write_text(
        '<SmartObjects>\n<Object model="Robot" pos="(0,0,0)" scale="(1,1,1)"/>\n</SmartObjects>'
    )
    r = runner.invoke(app, ["layout", "show", str(bad), "--out", str(tmp_path / "b.png")])
    assert r.exit_code == 2 and "bad.xml:2: unknown model 'Robot'" in r.output
    assert not (tmp_path / "b.png").exists()


def test_config_show_and_write(tmp_path: Path) -> None:
    r = runner.invoke(app, ["config", "show", "profile=tiny"])
    assert r.exit_code == 0 and "profile_name: tiny" in r.output
    r = runner.invoke(app, ["config", "show", "heatmap.human_radius_m=-1"])
    assert r.exit_code == 2 and "heatmap.human_radius_m must be > 0, got -1" in r.output
    r = runner.invoke(
        app, ["config", "write-params", "profile=tiny", "--out", str(tmp_path / "p.yaml")]
    )
    assert r.exit_code == 0 and "profile_name: tiny" in (tmp_path / "p.yaml").read_text()


def test_config_composes_outside_a_checkout(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Away from any conf/ (and without HEATFLEET_ROOT) the installed conf/ is composed."""
    from heatfleet.config import PACKAGED_CONF, compose, conf_dir

    monkeypatch.delenv("HEATFLEET_ROOT", raising=False)
    monkeypatch.chdir(tmp_path)
    assert conf_dir() == PACKAGED_CONF
    r = runner.invoke(app, ["config", "show", "profile=tiny"])
    assert r.exit_code == 0 and "profile_name: tiny" in r.output
    assert compose(["profile=tiny"]) == compose(["profile=tiny"], root=ROOT)


WFC_SAMPLES = Path(__file__).resolve().parents[1] / "data/external/wfc-samples"


def test_wfc_command(external: Path, tmp_path: Path) -> None:
    out = tmp_path / "flowers.png"
    r = runner.invoke(
        app,
        [
            "wfc",
            str(WFC_SAMPLES / "Flowers.png"),
            "--n",
            "3",
            "--size",
            "32",
            "--periodic",
            "--symmetry",
            "2",
            "--ground",
            "--seed",
            "4",
            "--out",
            str(out),
        ],
    )
    assert r.exit_code == 0, r.output
    assert "complete" in r.output
    from PIL import Image

    assert Image.open(out).size == (32, 32)
    r = runner.invoke(
        app, ["wfc", str(WFC_SAMPLES / "RedMaze.png"), "--n", "5", "--out", str(tmp_path / "x.png")]
    )
    assert r.exit_code == 2 and "larger than the 4×4 sample" in r.output
    r = runner.invoke(
        app,
        ["wfc", str(WFC_SAMPLES / "RedMaze.png"), "--size", "0", "--out", str(tmp_path / "x.png")],
    )
    assert r.exit_code == 2 and "--size: must be a positive number" in r.output
    assert not (tmp_path / "x.png").exists()
    r = runner.invoke(
        app,
        [
            "wfc",
            str(WFC_SAMPLES / "Chess.png"),
            "--n",
            "2",
            "--size",
            "47",
            "--periodic",
            "--max-attempts",
            "3",
            "--out",
            str(tmp_path / "c.png"),
        ],
    )
    assert r.exit_code == 1 and "failed 3 attempt(s)" in r.output


def test_plan_commands(external: Path, tmp_path: Path) -> None:
    r = runner.invoke(
        app,
        [
            "plan",
            "field",
            str(STAR_XML),
            "--goal",
            "station3",
            "--bounds=-50,-50,50,50",
            "--out",
            str(tmp_path / "f.npy"),
        ],
    )
    assert r.exit_code == 0, r.output
    field = np.load(tmp_path / "f.npy")
    assert field.shape == (101, 101) and np.isfinite(field).mean() > 0.8
    r = runner.invoke(
        app,
        [
            "plan",
            "path",
            str(STAR_XML),
            "--from=-45,45",
            "--to",
            "WS8B",
            "--bounds=-50,-50,50,50",
            "--out",
            str(tmp_path / "p.png"),
        ],
    )
    assert r.exit_code == 0, r.output
    assert "path of" in r.output and (tmp_path / "p.png").stat().st_size > 10_000
    r = runner.invoke(
        app,
        [
            "plan",
            "path",
            str(STAR_XML),
            "--from=0,4.77",
            "--to",
            "WS8B",
            "--bounds=-50,-50,50,50",
            "--out",
            str(tmp_path / "q.png"),
        ],
    )
    assert r.exit_code == 2 and "lies in an obstacle" in r.output
    r = runner.invoke(
        app, ["plan", "field", str(STAR_XML), "--goal", "nowhere", "--out", str(tmp_path / "g.npy")]
    )
    assert r.exit_code == 2 and "is no station" in r.output and not (tmp_path / "g.npy").exists()
    bad = tmp_path / "cost.npy"
    np.save(bad, np.ones((3, 3)))
    r = runner.invoke(
        app,
        [
            "plan",
            "field",
            str(STAR_XML),
            "--goal",
            "coffee",
            "--cost",
            str(bad),
            "--bounds=-50,-50,50,50",
            "--out",
            str(tmp_path / "h.npy"),
        ],
    )
    assert r.exit_code == 2 and "cost grid has shape (3, 3)" in r.output
