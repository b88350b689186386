"""Temporary objects (carts, pallets): validation, what stands when, the per-second timeline."""

from __future__ import annotations

import numpy as np
import pytest

from heatfleet.heatmap.temporary import TemporaryObject, TemporaryObjects


def _objects() -> TemporaryObjects:
    return TemporaryObjects(
        6,
        (
            TemporaryObject("pallet1", "pallet", 4, 7, (2, 3)),
            TemporaryObject("cart1", "cart", 2, 5, (1, 2)),
        ),
    )


def test_objects_are_ordered_by_appearance_and_listed_per_cell() -> None:
    objects = _objects()
    assert [o.name for o in objects.objects] == ["cart1", "pallet1"]
    assert len(objects) == 2 and objects.kinds() == {"cart1": "cart", "pallet1": "pallet"}
    assert objects.standing(1) == () and [o.name for o in objects.standing(4)] == [
        "cart1",
        "pallet1",
    ]
    assert objects.names_by_cell(4) == {1: ["cart1"], 2: ["cart1", "pallet1"], 3: ["pallet1"]}
    assert objects.names_by_cell(5) == {2: ["pallet1"], 3: ["pallet1"]}  # t_to is excluded
    assert objects.names_by_cell(7) == {}


def test_timeline_gives_the_state_of_every_second() -> None:
    tl = _objects().timeline(9)
    assert tl.state.tolist() == [0, 0, 1, 1, 2, 3, 3, 0, 0]
    assert tl.keys == ((), ("cart1",), ("cart1", "pallet1"), ("pallet1",))
    assert tl.masks.shape == (4, 6) and tl.masks.dtype == np.bool_
    assert not tl.masks[0].any()  # state 0: nothing stands
    assert np.flatnonzero(tl.masks[1]).tolist() == [1, 2]
    assert np.flatnonzero(tl.masks[2]).tolist() == [1, 2, 3]
    assert np.flatnonzero(tl.masks[3]).tolist() == [2, 3]
    assert tl.key_at(4) == ("cart1", "pallet1") and tl.key_at(9) == () and tl.key_at(-1) == ()
    assert np.flatnonzero(tl.mask_at(6)).tolist() == [2, 3] and not tl.mask_at(20).any()


def test_timeline_keeps_state_zero_empty_and_stops_at_n_frames() -> None:
    objects = TemporaryObjects(4, (TemporaryObject("cart1", "cart", 0, 10, (0,)),))
    tl = objects.timeline(3)
    assert tl.state.tolist() == [1, 1, 1]
    assert tl.keys == ((), ("cart1",)) and not tl.masks[0].any()
    empty = TemporaryObjects(4).timeline(2)
    assert empty.state.tolist() == [0, 0] and empty.keys == ((),) and empty.masks.shape == (1, 4)
    late = TemporaryObjects(4, (TemporaryObject("p", "pallet", 5, 6, (1,)),)).timeline(3)
    assert late.state.tolist() == [0, 0, 0] and late.keys == ((),)
    assert TemporaryObjects(4).timeline(0).state.size == 0


@pytest.mark.parametrize(
    ("objects", "message"),
    [
        (
            (TemporaryObject("a", "cart", 0, 1, (0,)), TemporaryObject("a", "cart", 2, 3, (1,))),
            "unique",
        ),
        ((TemporaryObject("a", "wall", 0, 1, (0,)),), "kind 'wall'"),
        ((TemporaryObject("a", "cart", -1, 1, (0,)),), r"stands \[-1, 1\)"),
        ((TemporaryObject("a", "cart", 3, 3, (0,)),), r"stands \[3, 3\)"),
        ((TemporaryObject("a", "cart", 0, 1, ()),), "outside 0..3"),
        ((TemporaryObject("a", "cart", 0, 1, (0, 4)),), "outside 0..3"),
        ((TemporaryObject("a", "cart", 0, 1, (-1,)),), "outside 0..3"),
    ],
)
def test_bad_objects_are_refused(objects: tuple[TemporaryObject, ...], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        TemporaryObjects(4, objects)
