"""Field D* repaired instead of recomputed when cell costs or the goal change.

:class:`FieldRepair` keeps one field and its queue between updates: Lifelong Planning A*
(Koenig, Likhachev & Furcy 2004) on Field D*'s interpolated update, as in the incremental form
of Field D* (Ferguson & Stentz 2006). Each node holds its value ``g`` and the value its
neighbours' values give it, ``rhs = min(goal, best triangle)``; a cost change re-evaluates
``rhs`` at the corners of the changed cells, and only the nodes left inconsistent
(``g != rhs``), and those their change reaches, are processed, in key order.

The result equals a full recomputation (:func:`heatfleet.planning.fields.distance_field`): the
update never rises when a neighbour's value falls and depends only on lower neighbours, so the
field is the unique solution of ``g = rhs`` whatever order it is reached in (property tests
hold them equal to 1e-9 over random cost changes).

**Focus.** With ``settle`` nodes (the ones a robot will read), the keys add the heuristic of
the A*-ordered solve (:data:`heatfleet.planning.kernel.FOCUS_SLOPE`): nodes still come after
everything they depend on, and the update stops once those nodes are consistent and no queued
key is lower, so the nodes behind the robot, away from the goal, are never touched. The queue
is kept between updates; when the focus moves, D* Lite's key offset (the heuristic's largest
change, added to every new key) keeps the queued keys lower bounds, and an entry found below
its node's key is queued again with the right one.

A repair that would process more nodes than the last fresh solve did is abandoned for a
fresh solve, so it never costs much more than one.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Hashable, Sequence
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from heatfleet.followers import ReplanMode
from heatfleet.planning import kernel as K
from heatfleet.planning.fields import (
    PlanningError,
    check_cost,
    checked_problem,
    distance_fields,
    pool,
)

Replan = tuple[Hashable, NDArray[np.floating], NDArray[np.floating], NDArray[np.bool_] | None]
"""A field asked of a :class:`Replanner`: its key, the costs ``[ny, nx]``, the goal's values
``[ny+1, nx+1]`` and the nodes to settle (None: all)."""

Nodes = tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.bool_],
    NDArray[np.int8],
]
"""A repair's padded flat node arrays: ``g``, ``rhs``, the goal's values, the border, and the
triangle each ``rhs`` comes from (-1: the goal's value or none)."""

DONE, OUT_OF_BUDGET, FULL = 0, 1, 2
"""How a repair's loop ended: settled as asked, stopped after its budget of nodes, or stopped
for room in its queue (grow it and go on)."""


@numba.njit(cache=True, inline="always")
def _key(
    g: NDArray[np.float64], rhs: NDArray[np.float64], p: int, focus: NDArray[np.float64]
) -> float:
    """Node ``p``'s queue key: ``min(g, rhs)``, plus, with a focus ``[col, row, slope, row
    width, offset]`` of slope > 0, the heuristic to it and the key offset."""
    k = float(min(g[p], rhs[p]))
    if focus[2] > 0.0:
        k += K.heuristic(p, focus, int(focus[3])) + focus[4]
    return k


@numba.njit(cache=True, inline="always")
def _reevaluate(nodes: Nodes, cost: NDArray[np.float64], p: int, off: NDArray[np.int64]) -> None:
    """Recompute ``rhs`` of node ``p`` (and its triangle) from its neighbours' values and its
    goal value."""
    g, rhs, g0, _, via = nodes
    best, tri = K.best_triangle(g, cost, p, off)
    if g0[p] <= best:
        best, tri = g0[p], -1
    rhs[p] = best
    via[p] = tri


@numba.njit(cache=True, inline="always")
def _reads(via: NDArray[np.int8], s: int, k: int) -> bool:
    """Whether node ``s``'s ``rhs`` comes from a triangle holding its neighbour ``k``."""
    t = via[s]
    return bool(t == k or t == (k + 7) % 8)


@numba.njit(cache=True, nogil=True)
def _repair(
    nodes: Nodes,
    cost: NDArray[np.float64],
    touched: NDArray[np.int64],
    watch: NDArray[np.int64],
    focus: NDArray[np.float64],
    heap: tuple[NDArray[np.float64], NDArray[np.int64], int],
    budget: int,
) -> tuple[int, int, int]:
    """Re-evaluate the ``touched`` nodes, then process the inconsistent nodes in key order until
    none is left or, with ``watch`` nodes, until they are consistent and no key is lower.

    Args:
        nodes: the padded flat node arrays, updated in place.
        cost: the padded flat cells (already the new ones).
        touched: flat nodes whose cells or goal value changed (real nodes only).
        watch: flat nodes the caller reads (empty: all).
        focus: the heuristic's ``[col, row, slope, row width, key offset]`` (slope 0: none).
        heap: the queue's keys, values and size (room for ``touched``, then for 9 entries a
            processed node), updated in place; size 0 to queue every inconsistent node afresh.
        budget: the most nodes to process.

    Returns:
        The queue's new size, the number of nodes processed and :data:`DONE`,
        :data:`OUT_OF_BUDGET` (the field is unfinished: start afresh) or :data:`FULL` (the
        state is whole: grow the queue and call again).
    """
    g, rhs, _, _, _ = nodes
    keys, vals, _ = heap
    off = K.offsets(int(focus[3]))
    size = _queue_changes(nodes, cost, touched, focus, heap)
    watched = np.zeros(g.size, dtype=np.bool_)
    watched[watch] = True
    need = -np.inf  # the watched nodes' largest key (inf: one inconsistent), when last looked at
    expanded = 0
    while size > 0:
        k, p = keys[0], vals[0]
        now = _key(g, rhs, p, focus)
        if g[p] == rhs[p] or k != now:  # stale; or queued before the focus moved: again
            _, _, size = K.heap_pop(keys, vals, size)
            if g[p] != rhs[p] and k < now:
                size = K.heap_push(keys, vals, size, now, p)
            continue
        if watch.size > 0 and k >= need:
            need = _settled(g, rhs, watch, focus)
            if k >= need:
                break
        if expanded == budget:
            return size, expanded, OUT_OF_BUDGET
        if size + 9 > keys.size:
            return size, expanded, FULL
        _, _, size = K.heap_pop(keys, vals, size)
        expanded += 1
        size = _expand(nodes, cost, p, off, focus, keys, vals, size)
        if watched[p] or (watch.size > 0 and _any_around(watched, p, off)):
            need = -np.inf  # a watched node may have become consistent: look again
    return size, expanded, DONE


@numba.njit(cache=True, inline="always")
def _queue_changes(
    nodes: Nodes,
    cost: NDArray[np.float64],
    touched: NDArray[np.int64],
    focus: NDArray[np.float64],
    heap: tuple[NDArray[np.float64], NDArray[np.int64], int],
) -> int:
    """Re-evaluate the ``touched`` nodes and queue those left inconsistent (every inconsistent
    node first, when the queue is empty); the queue's new size."""
    g, rhs, _, _, _ = nodes
    keys, vals, size = heap
    off = K.offsets(int(focus[3]))
    if size == 0:
        for p in range(g.size):
            if g[p] != rhs[p]:
                size = K.heap_push(keys, vals, size, _key(g, rhs, p, focus), p)
    for p in touched:
        _reevaluate(nodes, cost, p, off)
        if g[p] != rhs[p]:
            size = K.heap_push(keys, vals, size, _key(g, rhs, p, focus), p)
    return size


@numba.njit(cache=True, inline="always")
def _settled(
    g: NDArray[np.float64],
    rhs: NDArray[np.float64],
    watch: NDArray[np.int64],
    focus: NDArray[np.float64],
) -> float:
    """The largest key of the ``watch`` nodes, ``inf`` while any of them is inconsistent."""
    most = -np.inf
    for p in watch:
        if g[p] != rhs[p]:
            return np.inf
        most = max(most, _key(g, rhs, p, focus))
    return most


@numba.njit(cache=True, inline="always")
def _any_around(mask: NDArray[np.bool_], p: int, off: NDArray[np.int64]) -> bool:
    """Whether ``mask`` marks one of node ``p``'s 8 neighbours."""
    for n in range(8):
        if mask[p + off[n]]:
            return True
    return False


@numba.njit(cache=True, inline="always")
def _expand(
    nodes: Nodes,
    cost: NDArray[np.float64],
    p: int,
    off: NDArray[np.int64],
    focus: NDArray[np.float64],
    keys: NDArray[np.float64],
    vals: NDArray[np.int64],
    size: int,
) -> int:
    """Process inconsistent node ``p``; the queue's new size. Over-consistent, it settles at
    its ``rhs`` and the neighbours it lowers are queued (only the two triangles through ``p``
    can fall, and only to above ``g[p]``); under-consistent, its value is forgotten and it and
    the neighbours whose ``rhs`` came through it re-derive theirs."""
    g, rhs, _, border, via = nodes
    lowered = g[p] > rhs[p]
    if lowered:
        g[p] = rhs[p]
    else:
        g[p] = np.inf
        _reevaluate(nodes, cost, p, off)
        if g[p] != rhs[p]:
            size = K.heap_push(keys, vals, size, _key(g, rhs, p, focus), p)
    for n in range(8):
        s = p + off[n]
        back = (n + 4) % 8  # p, seen from s
        if border[s]:
            continue
        if lowered:
            if rhs[s] <= g[p]:
                continue
            v, t = K.best_through(g, cost, s, back, off)
            if not v < rhs[s]:
                continue
            rhs[s] = v
            via[s] = t
        elif _reads(via, s, back):
            _reevaluate(nodes, cost, s, off)
        else:
            continue
        if g[s] != rhs[s]:
            size = K.heap_push(keys, vals, size, _key(g, rhs, s, focus), s)
    return size


@numba.njit(cache=True)
def _take_cost(
    stored: NDArray[np.float64], new: NDArray[np.float64], w: int
) -> tuple[NDArray[np.int64], int, float]:
    """Copy the costs ``new [ny, nx]`` into the padded cells ``stored`` (row width ``w``).

    Returns:
        The flat nodes at the corners of the cells that changed, -1 (or, for a NaN or a cost
        <= 0, its flat index in ``new``, ``stored`` then left as it was) and the least finite
        cost (``inf``: none).
    """
    ny, nx = new.shape
    least = np.inf
    for j in range(ny):
        for i in range(nx):
            c = new[j, i]
            if not c > 0.0:
                return np.empty(0, dtype=np.int64), j * nx + i, least
            least = min(least, c)
    nodes = np.empty(4 * ny * nx, dtype=np.int64)
    n = 0
    for j in range(ny):
        for i in range(nx):
            q = (j + 1) * w + i + 1
            if stored[q] != new[j, i]:
                stored[q] = new[j, i]
                nodes[n : n + 4] = (q, q + 1, q + w, q + w + 1)
                n += 4
    return nodes[:n].copy(), -1, least


@numba.njit(cache=True)
def _take_goal(
    stored: NDArray[np.float64], new: NDArray[np.float64], cell: float, w: int
) -> NDArray[np.int64]:
    """Copy the goal's values ``new [ny+1, nx+1]`` (metres) into the padded nodes ``stored``
    (cell units, row width ``w``); the flat nodes whose value changed."""
    nny, nnx = new.shape
    nodes = np.empty(nny * nnx, dtype=np.int64)
    n = 0
    for j in range(nny):
        for i in range(nnx):
            p = (j + 1) * w + i + 1
            v = new[j, i] / cell
            if stored[p] != v:
                stored[p] = v
                nodes[n] = p
                n += 1
    return nodes[:n].copy()


@numba.njit(cache=True)
def _free_nodes(cost: NDArray[np.float64], mask: NDArray[np.bool_], w: int) -> NDArray[np.int64]:
    """The padded flat nodes of ``mask`` that touch a free cell."""
    off = K.offsets(w)
    out = np.empty(mask.sum(), dtype=np.int64)
    n = 0
    for p in np.flatnonzero(mask):
        if K.touches_free(cost, int(p), off):
            out[n] = p
            n += 1
    return out[:n].copy()


@numba.njit(cache=True)
def _field_out(g: NDArray[np.float64], watch: NDArray[np.int64]) -> NDArray[np.float64]:
    """``g`` on the ``watch`` nodes, ``inf`` elsewhere; all of ``g`` without them."""
    if watch.size == 0:
        return g.copy()
    out = np.full(g.size, np.inf)
    for p in watch:
        out[p] = g[p]
    return out


class FieldRepair:
    """One Field D* field to a goal, repaired as the cell costs and the goal's values change.

    Args:
        cost: traversal cost per cell ``[ny, nx]`` (> 0; ``inf`` for obstacles).
        goal: initial node values ``[ny+1, nx+1]`` in metres (see
            :func:`heatfleet.planning.fields.distance_field`).
        cell: cell size in metres.

    Nothing is solved until the first :meth:`update`. :attr:`expanded` counts the nodes the
    last one processed (a repair given up included), :attr:`fresh` whether it ended in a fresh
    solve (the first, or after a repair that would have cost more than the last fresh solve).
    """

    def __init__(self, cost: NDArray[np.floating], goal: NDArray[np.floating], cell: float = 1.0):
        c, g0 = checked_problem(cost, goal, cell, "field_dstar")
        self.cell = cell
        self.shape = g0.shape
        self._w = g0.shape[1] + 2
        self._cost = K.pad_cost(c)
        self._border = K.border(*g0.shape)
        self._g0 = K.pad_nodes(g0)
        self._g = np.full_like(self._g0, np.inf)
        self._rhs = self._g0.copy()
        self._via = np.full(self._g.size, -1, dtype=np.int8)
        finite = c[np.isfinite(c)]
        self._min_cost = float(finite.min()) if finite.size else 1.0
        self._keys = np.empty(1024)  # grown as needed (:meth:`_room`)
        self._vals = np.empty(1024, dtype=np.int64)
        self._size = 0  # 0: queue the inconsistent nodes afresh
        self._slope = -1.0  # the heuristic's slope the queue was keyed with (-1: none yet)
        self._focus = np.zeros(2)
        self._offset = 0.0
        self._fresh_cost = 2 * self._g.size  # nodes the last fresh solve processed
        self.expanded = 0
        self.fresh = True

    def update(
        self,
        cost: NDArray[np.floating] | None = None,
        goal: NDArray[np.floating] | None = None,
        settle: NDArray[np.bool_] | None = None,
    ) -> NDArray[np.float64]:
        """The field after the cells take the costs ``cost`` and the goal the values ``goal``
        (None: unchanged), repaired from the last one.

        Args:
            cost: the new costs ``[ny, nx]``.
            goal: the new goal values ``[ny+1, nx+1]`` in metres.
            settle: the nodes ``[ny+1, nx+1]`` whose values are needed (None: all).

        Returns:
            ``[ny+1, nx+1]`` in cost·metres: the full recomputation's values on the nodes of
            ``settle`` that touch a free cell (on every node without it), ``inf`` elsewhere.

        Raises:
            PlanningError: bad costs or goal values (the field is then left as it was).
        """
        self._check_goal(goal)
        touched = [self._set_cost(cost), self._set_goal(goal)]
        watch = self._watch(settle)
        self.fresh = self._size == 0 and self._slope < 0
        self.expanded = 0
        status = self._run(np.concatenate(touched), watch, self._fresh_cost)
        if status == OUT_OF_BUDGET:  # a repair dearer than solving afresh: do that
            self._g[:] = np.inf
            self._rhs[:] = self._g0
            self._via[:] = -1
            self._size, self._slope, self.fresh = 0, -1.0, True
            wasted = self.expanded
            self._run(np.empty(0, dtype=np.int64), watch, -1)
            self._fresh_cost = max(self.expanded - wasted, 64)
        elif self.fresh:
            self._fresh_cost = max(self.expanded, 64)
        return K.unpad_nodes(_field_out(self._g, watch), *self.shape) * self.cell

    def _run(self, touched: NDArray[np.int64], watch: NDArray[np.int64], budget: int) -> int:
        """Repair with at most ``budget`` nodes processed (-1: no limit), the queue grown as
        needed, adding them to :attr:`expanded`; how it ended (:data:`DONE` or
        :data:`OUT_OF_BUDGET`)."""
        focus = self._focus_on(watch)
        nodes = (self._g, self._rhs, self._g0, self._border, self._via)
        spent = 0
        status = FULL
        while status == FULL:
            self._room(touched.size + (self._g.size if self._size == 0 else 0) + 16)
            heap = (self._keys, self._vals, self._size)
            left = budget - spent if budget >= 0 else -1
            self._size, done, status = _repair(nodes, self._cost, touched, watch, focus, heap, left)
            spent += done
            self.expanded += done
            touched = touched[:0]
        return status

    def _room(self, more: int) -> None:
        """Grow the queue to hold ``more`` entries beyond its size, and a processed node's."""
        need = self._size + more + 16
        if need > self._keys.size:
            cap = max(need, 2 * self._keys.size)
            self._keys = np.concatenate((self._keys[: self._size], np.empty(cap - self._size)))
            self._vals = np.concatenate(
                (self._vals[: self._size], np.empty(cap - self._size, dtype=np.int64))
            )

    def _set_cost(self, cost: NDArray[np.floating] | None) -> NDArray[np.int64]:
        """Take the new costs; the flat nodes at the corners of the cells that changed."""
        if cost is None:
            return np.empty(0, dtype=np.int64)
        c = np.asarray(cost, dtype=np.float64)
        want = (self.shape[0] - 1, self.shape[1] - 1)
        if c.shape != want:
            raise PlanningError(f"cost must keep the shape {want}, got {c.shape}")
        nodes, bad, least = _take_cost(self._cost, c, self._w)
        if bad >= 0:
            check_cost(c)  # raises, naming the cell
        if least < np.inf:
            self._min_cost = least
        return nodes

    def _check_goal(self, goal: NDArray[np.floating] | None) -> None:
        """Refuse bad goal values (the wrong shape, none finite) before anything is taken."""
        if goal is None:
            return
        if np.shape(goal) != self.shape:
            raise PlanningError(f"goal must have the node shape {self.shape}, got {np.shape(goal)}")
        if not np.isfinite(goal).any():
            raise PlanningError("the goal has no node: every initial value is inf")

    def _set_goal(self, goal: NDArray[np.floating] | None) -> NDArray[np.int64]:
        """Take the new goal values (metres); the flat nodes whose value changed."""
        if goal is None:
            return np.empty(0, dtype=np.int64)
        return _take_goal(self._g0, np.asarray(goal, dtype=np.float64), self.cell, self._w)

    def _watch(self, settle: NDArray[np.bool_] | None) -> NDArray[np.int64]:
        """The flat nodes of ``settle`` that touch a free cell (none without it)."""
        if settle is None:
            return np.empty(0, dtype=np.int64)
        if settle.shape != self.shape:
            want = self.shape
            raise PlanningError(
                f"a settle mask must have the node shape {want}, got {settle.shape}"
            )
        return _free_nodes(self._cost, K.pad_mask(settle), self._w)

    def _focus_on(self, watch: NDArray[np.int64]) -> NDArray[np.float64]:
        """The heuristic's ``[col, row, slope, row width, key offset]`` for this update; the
        queue is emptied to be keyed afresh when the slope changed (or it grew large)."""
        slope = K.FOCUS_SLOPE * self._min_cost if watch.size else 0.0
        col = float((watch % self._w).mean()) if watch.size else 0.0
        row = float((watch // self._w).mean()) if watch.size else 0.0
        if slope != self._slope or self._size > 4 * self._g.size:  # or the queue is mostly stale
            self._offset, self._size = 0.0, 0
        else:  # D* Lite: the heuristic moved by at most this much
            self._offset += slope * math.hypot(col - self._focus[0], row - self._focus[1])
        self._slope = slope
        self._focus[:] = col, row
        return np.array([col, row, slope, self._w, self._offset])


class Replanner:
    """The fields a follower that replans every second asks for, by key (a robot, say):
    recomputed each time (``recompute``: settled around the nodes read, A* order) or repaired
    from the key's previous field (``repair``, :class:`FieldRepair`); the same values either
    way. Repairing pays when few cells change between calls (a few moving workers), recomputing
    when many do (see ``docs/BENCHMARKS.md``). At most ``keep`` repairs are kept, the least
    recently used dropped; a key whose grid changed shape starts afresh.

    Args:
        mode: ``recompute`` or ``repair``.
        cell: cell size in metres.
        keep: how many repairs to keep.
    """

    def __init__(self, mode: ReplanMode = "recompute", cell: float = 1.0, keep: int = 64):
        if mode not in ("recompute", "repair"):
            raise PlanningError(f"a replanner recomputes or repairs, got mode {mode!r}")
        self.mode, self.cell, self.keep = mode, cell, keep
        self._repairs: OrderedDict[Hashable, FieldRepair] = OrderedDict()

    def fields(self, problems: Sequence[Replan], threads: int = 1) -> list[NDArray[np.float64]]:
        """The field of each :data:`Replan` ``(key, cost, goal, settle)``, ``[ny+1, nx+1]`` in
        cost·metres (exact on the nodes of ``settle`` that touch a free cell, ``inf`` where
        not settled), solved on up to ``threads`` threads at once.

        Raises:
            PlanningError: bad costs or goals, or a key twice in one call.
        """
        keys = [p[0] for p in problems]
        if len(set(keys)) != len(keys):
            raise PlanningError(f"a field is asked for twice in one call: keys {keys}")
        if self.mode == "recompute":
            pairs = [(cost, goal) for _, cost, goal, _ in problems]
            return distance_fields(
                pairs, self.cell, threads=threads, settle=[p[3] for p in problems]
            )
        work = [
            (self._repair(key, cost, goal), cost, goal, near) for key, cost, goal, near in problems
        ]

        def solve(item: tuple[FieldRepair, Any, Any, Any]) -> NDArray[np.float64]:
            rep, cost, goal, near = item
            return rep.update(cost, goal, near)

        if threads <= 1 or len(work) <= 1:
            return [solve(w) for w in work]
        return list(pool(threads).map(solve, work))

    def _repair(
        self, key: Hashable, cost: NDArray[np.floating], goal: NDArray[np.floating]
    ) -> FieldRepair:
        """The kept repair of ``key`` (a new one when none, or on another grid)."""
        rep = self._repairs.pop(key, None)
        if rep is None or rep.shape != np.shape(goal):
            rep = FieldRepair(cost, goal, self.cell)
        self._repairs[key] = rep
        while len(self._repairs) > self.keep:
            self._repairs.popitem(last=False)
        return rep
