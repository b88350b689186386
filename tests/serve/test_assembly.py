"""Frames from detections: one person seen twice counted once, blind spots unobserved, the
snapshot rule, cameras that fall silent, frames closed in order without gaps."""

from __future__ import annotations

import numpy as np
import pytest

from heatfleet.grid import GridSpec, disk_cells
from heatfleet.serve.assembly import AssemblyRule, Detections, FrameAssembler
from heatfleet.serve.cameras import Camera

GRID = GridSpec(0.0, 0.0, 1.0, 10, 6)
LEFT = Camera("left", ((0, 0), (6, 0), (6, 6), (0, 6)))
RIGHT = Camera("right", ((4, 0), (8, 0), (8, 6), (4, 6)))  # x 8..10: seen by none


def det(
    t: list[float], x: list[float], y: list[float], track: list[int] | None = None
) -> Detections:
    n = len(t)
    tr = np.full(n, -1) if track is None else np.array(track)
    return Detections(np.array(t, float), np.array(x, float), np.array(y, float), tr, np.ones(n))


def expected_counts(points: list[tuple[float, float]]) -> np.ndarray:
    xs, ys = np.array(points).T
    _, cells = disk_cells(GRID, xs, ys, 0.3)
    return np.bincount(cells, minlength=GRID.n_cells).reshape(GRID.shape)


def test_a_person_in_the_overlap_counts_once_and_blind_cells_are_unobserved() -> None:
    a = FrameAssembler(GRID, [LEFT, RIGHT], AssemblyRule(merge_m=0.5))
    a.add("left", det([0.0, 0.0], [5.0, 1.5], [3.0, 2.5]), until=1.0)
    a.add("right", det([0.0], [5.2], [3.1]), until=1.0)
    (f,) = a.close_ready()
    assert f.t == 0 and len(f.people) == 2
    assert np.allclose(sorted(f.people.tolist()), [[1.5, 2.5], [5.1, 3.05]])
    assert np.array_equal(f.counts, expected_counts([(1.5, 2.5), (5.1, 3.05)]))
    xs, _ = GRID.cell_centers()
    assert np.array_equal(f.unobserved, xs > 8) and f.cameras_down == ()


def test_two_people_of_one_camera_are_never_merged() -> None:
    a = FrameAssembler(GRID, [LEFT], AssemblyRule(merge_m=1.0))
    a.add("left", det([0.0, 0.0], [2.0, 2.2], [2.0, 2.0]), until=1.0)
    assert len(a.close_ready()[0].people) == 2


def test_the_snapshot_takes_a_tracks_first_detection_and_the_first_untracked_frame() -> None:
    a = FrameAssembler(GRID, [LEFT], AssemblyRule())
    a.add("left", det([0.1, 0.5, 0.9], [1.0, 2.0, 3.0], [1.0, 1.0, 1.0], [7, 7, 7]), until=1.0)
    assert a.close_ready()[0].people.tolist() == [[1.0, 1.0]]
    a.add("left", det([1.2, 1.2, 1.6], [1.0, 3.0, 5.0], [1.0, 1.0, 1.0]), until=2.0)
    assert sorted(a.close_ready()[0].people.tolist()) == [[1.0, 1.0], [3.0, 1.0]]


def test_low_confidence_detections_are_left_out() -> None:
    a = FrameAssembler(GRID, [LEFT], AssemblyRule(min_confidence=0.5))
    d = det([0.0, 0.0], [1.0, 3.0], [1.0, 1.0])
    a.add("left", Detections(d.t, d.x, d.y, d.track, np.array([0.9, 0.2])), until=1.0)
    assert a.close_ready()[0].people.tolist() == [[1.0, 1.0]]


def test_a_frame_waits_for_every_camera_then_a_silent_one_is_down() -> None:
    a = FrameAssembler(GRID, [LEFT, RIGHT], AssemblyRule(camera_timeout_s=3.0))
    a.add("left", det([0.0], [1.0], [1.0]), until=1.0)
    assert a.close_ready() == []  # right has not reported second 0
    a.add("left", det([], [], []), until=3.5)
    assert a.close_ready() == []  # newest 3.5 < 0 + 1 + 3: not yet past the timeout
    a.add("left", det([], [], []), until=4.0)
    frames = a.close_ready()
    assert [f.t for f in frames] == [0]
    assert frames[0].cameras_down == ("right",) and frames[0].unobserved[:, 6:].all()
    a.add("right", det([1.5], [7.0], [1.0]), until=5.0)  # right is back: 1..3 close in order
    frames = a.close_ready()
    assert [f.t for f in frames] == [1, 2, 3] and frames[0].cameras_down == ()
    assert len(frames[0].people) == 1 and len(frames[1].people) == 0


def test_a_detection_in_a_closed_second_is_refused() -> None:
    a = FrameAssembler(GRID, [LEFT], AssemblyRule())
    a.add("left", det([3.0], [1.0], [1.0]), until=5.0)
    assert [f.t for f in a.close_ready()] == [3, 4]
    with pytest.raises(ValueError, match="already closed"):
        a.add("left", det([4.5], [1.0], [1.0]), until=6.0)
    with pytest.raises(KeyError):
        a.add("nowhere", det([], [], []), until=6.0)


def test_a_first_batch_without_detections_starts_at_its_watermarks_second() -> None:
    a = FrameAssembler(GRID, [LEFT], AssemblyRule())
    a.add("left", det([], [], []), until=1.0)
    assert [f.t for f in a.close_ready()] == [0]
    b = FrameAssembler(GRID, [LEFT], AssemblyRule())
    b.add("left", det([], [], []), until=7.5)
    assert b.open_s == 7 and b.close_ready() == []
