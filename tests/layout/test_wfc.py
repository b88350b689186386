"""WFC overlapping model: conformance on the reference samples, fixed cells, retries, bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from defusedxml import ElementTree

from heatfleet.layout.picture import read_indexed
from heatfleet.layout.wfc import (
    OverlappingWFC,
    WFCContradiction,
    WFCError,
    extract_patterns,
    windows,
)

SAMPLES = Path(__file__).resolve().parents[2] / "data" / "external" / "wfc-samples"


def _entries() -> list[tuple[str, dict]]:
    """Every <overlapping> entry of samples.xml whose PNG is shipped, with Program.cs defaults."""
    root = ElementTree.parse(SAMPLES / "samples.xml").getroot()
    out = []
    for k, el in enumerate(root.iter("overlapping")):
        name = el.get("name")
        if not (SAMPLES / f"{name}.png").is_file():
            continue
        size = int(el.get("size", 48))
        params = {
            "n": int(el.get("N", 3)),
            "width": int(el.get("width", size)),
            "height": int(el.get("height", size)),
            "periodic": el.get("periodic", "False") == "True",
            "periodic_input": el.get("periodicInput", "True") == "True",
            "symmetry": int(el.get("symmetry", 8)),
            "ground": el.get("ground", "False") == "True",
            "heuristic": {"Entropy": "entropy", "MRV": "mrv", "Scanline": "scanline"}[
                el.get("heuristic", "Entropy")
            ],
        }
        out.append(
            (f"{k:02d}-{name}-N{params['n']}-s{params['symmetry']}", {"name": name, **params})
        )
    return out


ENTRIES = _entries()


def test_every_shipped_sample_has_entries(external: Path) -> None:
    assert len(ENTRIES) == 16
    assert {e["name"] for _, e in ENTRIES} == {p.stem for p in SAMPLES.glob("*.png")}


@pytest.mark.parametrize(("label", "entry"), ENTRIES, ids=[label for label, _ in ENTRIES])
def test_reference_sample_conformance(external: Path, label: str, entry: dict) -> None:
    params = dict(entry)
    name = params.pop("name")
    sample, _ = read_indexed(SAMPLES / f"{name}.png")
    model = OverlappingWFC(sample, **params)
    if name == "Chess" and params["periodic"] and params["width"] % 2:
        # a 2-periodic checkerboard cannot wrap around an odd width: every attempt contradicts,
        # and the solver must say so rather than loop
        with pytest.raises(WFCContradiction, match="failed 5 attempt"):
            model.run(seed=1, max_attempts=5)
        return
    result = model.run(seed=1, max_attempts=30)
    assert result.complete and result.image.shape == (params["height"], params["width"])
    allowed = {tuple(p) for p in model.patterns.patterns}
    # the allowed patterns are exactly the sample's under the symmetries: recompute them here
    expected = {
        tuple(p)
        for p in extract_patterns(
            sample, params["n"], params["periodic_input"], params["symmetry"]
        ).patterns
    }
    assert allowed == expected
    got = windows(result.image, params["n"], params["periodic"])
    assert all(tuple(w) in allowed for w in got), f"{label}: a window is not a sample pattern"
    if params["ground"]:
        ground = tuple(model.patterns.patterns[-1])
        h, w = result.image.shape
        rows = got.reshape(h, w, -1)  # periodic: one window per pixel
        assert all(tuple(x) == ground for x in rows[h - 1])
        assert not any(tuple(x) == ground for x in rows[: h - 1].reshape(-1, rows.shape[2]))
        assert np.array_equal(result.image[-1], np.full(w, sample[-1, 0]))


def test_patterns_and_symmetry_by_hand() -> None:
    sample = np.array([[0, 1], [1, 1]])
    one = extract_patterns(sample, 2, True, 1)
    assert one.count == 4 and one.weights.sum() == 4  # 4 wrapped windows, each a rotation
    eight = extract_patterns(sample, 2, True, 8)
    assert eight.count == 4 and eight.weights.sum() == 32
    # the single 0 of the sample sits in every pattern once: propagator agrees on overlaps
    p = eight.patterns.reshape(-1, 2, 2)
    for d, (dx, dy) in enumerate(((-1, 0), (0, 1), (1, 0), (0, -1))):
        for t in range(eight.count):
            allowed = eight.prop_data[eight.prop_start[d, t] : eight.prop_start[d, t + 1]]
            for t2 in range(eight.count):
                ok = all(
                    p[t, y, x] == p[t2, y - dy, x - dx]
                    for y in range(max(dy, 0), min(dy + 2, 2))
                    for x in range(max(dx, 0), min(dx + 2, 2))
                )
                assert (t2 in allowed) == ok


def test_same_seed_same_picture() -> None:
    sample, _ = read_indexed(SAMPLES / "Knot.png")
    a = OverlappingWFC(sample, n=3, periodic=True).run(seed=5)
    b = OverlappingWFC(sample, n=3, periodic=True).run(seed=5)
    c = OverlappingWFC(sample, n=3, periodic=True).run(seed=6)
    assert np.array_equal(a.image, b.image) and not np.array_equal(a.image, c.image)


@pytest.mark.parametrize("heuristic", ["entropy", "mrv", "scanline"])
def test_heuristics_all_conform(heuristic: str) -> None:
    sample, _ = read_indexed(SAMPLES / "Rooms.png")
    model = OverlappingWFC(sample, n=3, width=24, height=24, periodic=True, heuristic=heuristic)  # type: ignore[arg-type]
    result = model.run(seed=2, max_attempts=30)
    allowed = {tuple(p) for p in model.patterns.patterns}
    assert all(tuple(w) in allowed for w in windows(result.image, 3, True))


def test_fixed_cells_are_kept() -> None:
    sample, _ = read_indexed(SAMPLES / "Rooms.png")
    model = OverlappingWFC(sample, n=3, width=30, height=30, periodic=False)
    wall, floor = sample[0, 0], 1 - sample[0, 0]
    fixed = np.full((30, 30), -1)
    fixed[0, :] = fixed[-1, :] = fixed[:, 0] = fixed[:, -1] = wall
    fixed[10:13, 10:13] = floor
    result = model.run(seed=0, max_attempts=50, fixed=fixed)
    assert np.array_equal(result.image[fixed >= 0], fixed[fixed >= 0])


def test_impossible_fixed_cells_are_refused() -> None:
    sample = np.array([[0, 0, 1, 1]] * 4)  # stripes: no 3x3 window is all 1
    model = OverlappingWFC(sample, n=3, width=10, height=10, periodic=True, symmetry=1)
    fixed = np.full((10, 10), -1)
    fixed[4:7, 4:7] = 1
    with pytest.raises(WFCError, match="fixed cells admit no pattern"):
        model.run(fixed=fixed)


def test_contradictions_are_bounded_and_reported() -> None:
    sample = np.array([[0, 1, 2], [1, 2, 0], [2, 0, 1]])
    model = OverlappingWFC(sample, n=2, width=7, height=7, periodic=True, symmetry=1)
    # a 3-periodic texture cannot wrap on 7 cells: every attempt contradicts
    with pytest.raises(WFCContradiction, match=r"failed 4 attempt\(s\)") as info:
        model.run(seed=10, max_attempts=4)
    assert info.value.attempts == 4 and [s for s, _, _ in info.value.where] == [10, 11, 12, 13]


def test_step_limit_leaves_cells_undecided() -> None:
    sample, _ = read_indexed(SAMPLES / "Knot.png")
    result = OverlappingWFC(sample, n=3, periodic=True).run(seed=0, limit=3)
    assert not result.complete and result.steps == 3 and (result.image == -1).any()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"n": 9}, "n must be 2..5"),
        ({"n": 5}, "larger than the 4×4 sample"),
        ({"width": 0}, "width must be a positive integer"),
        ({"symmetry": 3}, "symmetry must be 1, 2, 4 or 8"),
        ({"heuristic": "random"}, "heuristic must be one of"),
    ],
)
def test_bad_parameters_name_themselves(kwargs: dict, message: str) -> None:
    sample, _ = read_indexed(SAMPLES / "RedMaze.png")
    with pytest.raises(WFCError, match=message):
        OverlappingWFC(sample, **{"n": 2, **kwargs})
    with pytest.raises(WFCError, match="max_attempts must be >= 1"):
        OverlappingWFC(sample, n=2).run(max_attempts=0)


def test_config_and_cli_offer_the_heuristics_of_wfc() -> None:
    """config and the CLI spell out ``Heuristic`` (importing wfc loads numba): the same choices."""
    from typing import get_args, get_type_hints

    from heatfleet.cli.layout import wfc as wfc_command
    from heatfleet.config import GeneratorConfig
    from heatfleet.layout.wfc import HEURISTICS, Heuristic

    choices = get_args(Heuristic)
    assert set(choices) == set(HEURISTICS)
    assert get_args(GeneratorConfig.model_fields["heuristic"].annotation) == choices
    option = get_type_hints(wfc_command, include_extras=True)["heuristic"]
    assert get_args(get_args(option)[0]) == choices
