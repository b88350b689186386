"""The report page: every section's figures linked by relative path, Markdown tables rendered,
a missing figure refused naming the file and its stage."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from heatfleet.errors import InputError
from heatfleet.report import SECTIONS, build_report


def _tree(root: Path) -> Path:
    reports = root / "reports"
    for s in SECTIONS:
        for pattern in s.figures:
            path = reports / pattern.replace("*", "one")
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(b"GIF89a" if path.suffix == ".gif" else b"\x89PNG")
        for t in s.tables:
            (reports / t).parent.mkdir(parents=True, exist_ok=True)
            (reports / t).write_text(f"# {s.key}\n\n| a | b |\n|---|---|\n| 1 | 2 |\n")
    (reports / "rl" / "metrics.json").write_text(json.dumps({"wall_s": 12.5}))
    (root / "BENCHMARKS.md").write_text("# Benchmarks\n\n| case | s |\n|---|---|\n| x | 1 |\n")
    return reports


def test_every_section_figure_and_table_is_on_the_page(tmp_path: Path) -> None:
    reports = _tree(tmp_path)
    page, shown = build_report(reports, tmp_path / "BENCHMARKS.md", "tiny", ["layouts", "rl"])
    expected = sum(len(s.figures) for s in SECTIONS)
    assert len(shown) == expected == len(re.findall(r"<img ", page))
    for rel in shown:
        assert f'src="{rel}"' in page and (reports / rel).is_file()  # relative to reports/
    assert page.count("<table>") == sum(len(s.tables) for s in SECTIONS) + 2  # + bench, times
    assert "<td>rl</td><td>12.5</td>" in page
    assert page.startswith("<!DOCTYPE html>") and "(tiny profile)" in page


def test_a_missing_figure_names_the_file_and_the_stage(tmp_path: Path) -> None:
    reports = _tree(tmp_path)
    (reports / "fleet" / "figures" / "one.gif").unlink()
    with pytest.raises(InputError, match=r"fleet/figures/\*\.gif.*dvc repro fleet"):
        build_report(reports, tmp_path / "BENCHMARKS.md", "tiny", [])
    (reports / "rl" / "table.md").unlink()
    with pytest.raises(InputError, match=r"rl/table\.md.*dvc repro rl"):
        build_report(reports, tmp_path / "BENCHMARKS.md", "tiny", [])


def test_markdown_is_escaped_not_passed_through(tmp_path: Path) -> None:
    reports = _tree(tmp_path)
    (reports / "rl" / "table.md").write_text("| <script>x</script> |\n|---|\n| 1 |\n")
    page, _ = build_report(reports, tmp_path / "BENCHMARKS.md", "tiny", [])
    assert "<script>" not in page and "&lt;script&gt;" in page
