"""Objects that come and go (STAR §1.1: obstacles temporarily left on possible paths): carts and
pallets standing in cells for an interval of seconds, recorded with a run.

A run's :class:`TemporaryObjects` lists every object with the seconds it stood, ``[t_from,
t_to)``, and the cells its footprint overlapped (as static objects are listed in every cell they
overlap). :meth:`TemporaryObjects.timeline` turns them into what the robot side reads each
second: which objects stand and the cells they block.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

TEMPORARY_KINDS = ("cart", "pallet")
"""Kinds of temporary objects."""


@dataclass(frozen=True)
class TemporaryObject:
    """One object that stood in some cells from second ``t_from`` up to (not including)
    ``t_to``."""

    name: str
    kind: str
    t_from: int
    t_to: int
    cells: tuple[int, ...]
    """Flat indices of the cells its footprint overlaps (kept sorted, each once)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "cells", tuple(sorted({int(c) for c in self.cells})))

    def stands_at(self, t: int) -> bool:
        """Whether the object stands during second ``t``."""
        return self.t_from <= t < self.t_to


@dataclass(frozen=True)
class Timeline:
    """Per second, which temporary objects stand: ``state[t]`` indexes ``keys`` and ``masks``.

    State 0 is always the empty one (no object standing, an all-False mask).
    """

    state: NDArray[np.int32]
    """``[T]`` state id of every second."""
    keys: tuple[tuple[str, ...], ...]
    """``[S]`` the names of the objects standing in each state (sorted)."""
    masks: NDArray[np.bool_]
    """``[S, n_cells]`` the cells those objects overlap."""

    def key_at(self, t: int) -> tuple[str, ...]:
        """Names of the objects standing during second ``t`` (empty past the timeline)."""
        return self.keys[self.state[t]] if 0 <= t < self.state.size else ()

    def mask_at(self, t: int) -> NDArray[np.bool_]:
        """Flat ``[n_cells]`` cells blocked by temporary objects during second ``t``."""
        mask: NDArray[np.bool_] = self.masks[self.state[t] if 0 <= t < self.state.size else 0]
        return mask


@dataclass(frozen=True)
class TemporaryObjects:
    """The temporary objects of one run on a grid of ``n_cells`` cells (none: an empty tuple)."""

    n_cells: int
    objects: tuple[TemporaryObject, ...] = ()

    def __post_init__(self) -> None:
        names = [o.name for o in self.objects]
        if len(set(names)) != len(names):
            raise ValueError("temporary object names must be unique within a run")
        for o in self.objects:
            if o.kind not in TEMPORARY_KINDS:
                raise ValueError(
                    f"temporary object {o.name!r} has kind {o.kind!r}; expected {TEMPORARY_KINDS}"
                )
            if not 0 <= o.t_from < o.t_to:
                raise ValueError(
                    f"temporary object {o.name!r} stands [{o.t_from}, {o.t_to}): expected "
                    "0 <= t_from < t_to"
                )
            if not o.cells or min(o.cells) < 0 or max(o.cells) >= self.n_cells:
                raise ValueError(
                    f"temporary object {o.name!r} lists cells outside 0..{self.n_cells - 1} "
                    "(or none)"
                )
        order = sorted(self.objects, key=lambda o: (o.t_from, o.name))
        object.__setattr__(self, "objects", tuple(order))

    def __len__(self) -> int:
        return len(self.objects)

    def standing(self, t: int) -> tuple[TemporaryObject, ...]:
        """The objects standing during second ``t``, in order of appearance."""
        return tuple(o for o in self.objects if o.stands_at(t))

    def names_by_cell(self, t: int) -> dict[int, list[str]]:
        """``{cell: [name, …]}`` of the objects standing during second ``t``."""
        out: dict[int, list[str]] = {}
        for o in self.standing(t):
            for c in o.cells:
                out.setdefault(c, []).append(o.name)
        return out

    def kinds(self) -> dict[str, str]:
        """``{name: kind}`` of every object."""
        return {o.name: o.kind for o in self.objects}

    def timeline(self, n_frames: int) -> Timeline:
        """Which objects stand in each of the seconds ``0 … n_frames-1`` (see :class:`Timeline`)."""
        change = sorted({0, *(o.t_from for o in self.objects), *(o.t_to for o in self.objects)})
        state = np.zeros(max(n_frames, 0), dtype=np.int32)
        ids: dict[tuple[str, ...], int] = {(): 0}
        masks = [np.zeros(self.n_cells, dtype=bool)]
        for a, b in zip(change, [*change[1:], max(n_frames, 0)], strict=True):
            if a >= n_frames:
                break
            standing = self.standing(a)
            key = tuple(sorted(o.name for o in standing))
            if key not in ids:
                ids[key] = len(masks)
                mask = np.zeros(self.n_cells, dtype=bool)
                for o in standing:
                    mask[list(o.cells)] = True
                masks.append(mask)
            state[a:b] = ids[key]
        return Timeline(state, tuple(ids), np.stack(masks))
