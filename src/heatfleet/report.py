"""The pipeline's report: one static page (``reports/index.html``) over every stage's figures,
tables and metrics, opened from disk with no server.

Pictures are linked by relative paths into ``reports/`` (the page moves with the folder); the
Markdown tables the stages write (``tables.md``, ``table.md``) and ``docs/BENCHMARKS.md`` are
rendered into the page. Every section names the files it needs; a missing one is an error
naming the file and the stage that writes it, so the page is never published with holes.
"""

from __future__ import annotations

import html
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from markdown_it import MarkdownIt

from heatfleet.errors import InputError


@dataclass(frozen=True)
class Section:
    """One part of the page.

    Attributes:
        key: anchor id.
        title: heading.
        stage: the DVC stage that writes its files (for error messages).
        intro: one paragraph of plain text.
        tables: Markdown files (relative to ``reports/``), rendered in order.
        figures: glob patterns (relative to ``reports/``); each must match at least one file.
    """

    key: str
    title: str
    stage: str
    intro: str
    tables: tuple[str, ...] = ()
    figures: tuple[str, ...] = ()


# fmt: off
SECTIONS = (
    Section(
        "layouts", "Factory layouts", "layouts",
        "WFC sample bitmaps, then the generated layouts as pictures and as the simulator's "
        "objects (STAR's factory first).",
        figures=("samples/samples.png", "layouts/gallery.png", "sim_configs/figures/*.png"),
    ),
    Section(
        "simulation", "Crowd simulation and real detections", "simulate",
        "Workers of the generic behaviour profiles in the first simulated run, and the real "
        "ETH/UCY pedestrian tracks turned into heatmaps.",
        figures=("simulate/figures/*.gif", "simulate/figures/*.png", "detections/figures/*.gif",
                 "detections/figures/*.png"),
    ),
    Section(
        "average", "Average heatmaps", "average",
        "Mean occupancy per cell over a layout's planning runs (training and preparation runs of "
        "the split; no evaluated run).",
        figures=("average/figures/*.png",),
    ),
    Section(
        "costmaps", "Cost maps and Field D* distance fields", "costmaps",
        "Average heatmaps turned into cost levels, and the distance fields robots follow.",
        figures=("costmaps/figures/*.png",),
    ),
    Section(
        "forecast", "Heatmap forecasting", "forecaster",
        "CNN and spatio-temporal GNN forecasters against persistence, beside STAR's tables.",
        tables=("forecast/tables.md",),
        figures=("forecast/figures/*.png",),
    ),
    Section(
        "rl", "RL path follower", "rl",
        "Double DQN trained with a curriculum over worker counts, against the planning "
        "baselines on held-out runs and layouts.",
        tables=("rl/table.md",),
        figures=("rl/figures/*.png", "rl/figures/*.gif"),
    ),
    Section(
        "fleet", "Fleet", "fleet",
        "AMRs serving logistic tasks through a recorded run, each follower in turn.",
        tables=("fleet/table.md",),
        figures=("fleet/figures/*.png", "fleet/figures/*.gif"),
    ),
)
# fmt: on

_MD = MarkdownIt("commonmark", {"html": False}).enable("table")

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 0 auto; max-width: 1200px; padding: 1em; }
nav a { margin-right: 1em; }
figure { display: inline-block; margin: 0.5em; vertical-align: top; }
figure img { max-width: 560px; max-height: 560px; border: 1px solid #ccc; }
figcaption { font-size: 0.8em; color: #555; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.5em 0; }
th, td { border: 1px solid #ccc; padding: 2px 6px; }
section { border-top: 2px solid #333; margin-top: 2em; }
"""


def _figures(reports: Path, section: Section) -> list[Path]:
    out: list[Path] = []
    for pattern in section.figures:
        found = sorted(reports.glob(pattern))
        if not found:
            raise InputError(
                reports / pattern, f"no such figure: run `dvc repro {section.stage}` first"
            )
        out += [p for p in found if p not in out]
    return out


def _markdown(path: Path, stage: str) -> str:
    if not path.is_file():
        raise InputError(path, f"missing: run `dvc repro {stage}` first")
    return _MD.render(path.read_text())


def _timings(reports: Path, folders: Sequence[str]) -> str:
    rows = []
    for folder in folders:
        path = reports / folder / "metrics.json"
        if path.is_file():
            wall = json.loads(path.read_text()).get("wall_s")
            if isinstance(wall, int | float):
                rows.append(f"<tr><td>{folder}</td><td>{wall:.1f}</td></tr>")
    return "<table><tr><th>stage</th><th>wall time (s)</th></tr>" + "".join(rows) + "</table>"


def build_report(
    reports: Path, benchmarks_md: Path, profile: str, stage_folders: Sequence[str]
) -> tuple[str, list[str]]:
    """The page's HTML and the figures it shows (paths relative to ``reports``);
    ``stage_folders``: the folders under ``reports`` whose ``metrics.json`` give the stage
    times, in DAG order.

    Raises:
        InputError: naming the file and its stage when a figure or table is missing.
    """
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>heatfleet report ({html.escape(profile)} profile)</title>",
        f"<style>{_STYLE}</style></head><body>",
        f"<h1>heatfleet: the pipeline's report ({html.escape(profile)} profile)</h1>",
        "<nav>"
        + "".join(f'<a href="#{s.key}">{html.escape(s.title)}</a>' for s in SECTIONS)
        + '<a href="#benchmarks">Benchmarks</a><a href="#stages">Stage times</a></nav>',
    ]
    shown: list[str] = []
    for s in SECTIONS:
        parts.append(f'<section id="{s.key}"><h2>{html.escape(s.title)}</h2>')
        parts.append(f"<p>{html.escape(s.intro)}</p>")
        parts += [_markdown(reports / t, s.stage) for t in s.tables]
        for path in _figures(reports, s):
            rel = path.relative_to(reports).as_posix()
            shown.append(rel)
            name = html.escape(rel)
            parts.append(
                f'<figure><a href="{name}"><img src="{name}" alt="{name}" loading="eager"></a>'
                f"<figcaption>{name}</figcaption></figure>"
            )
        parts.append("</section>")
    parts.append('<section id="benchmarks"><h2>Benchmarks</h2>')
    parts.append(_markdown(benchmarks_md, "the benchmarks (make bench)"))
    parts.append('</section><section id="stages"><h2>Stage times</h2>')
    parts.append(_timings(reports, stage_folders) + "</section></body></html>")
    return "\n".join(parts) + "\n", shown
