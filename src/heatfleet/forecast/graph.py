"""Grid → graph (STAR §4.3.1, Figure 19): nodes are kept cells, edges link each node to itself
and its 8 neighbours in both directions.

Node ``n`` is the ``n``-th kept cell in flat order; ``edge_index [2, E]`` follows PyG (row 0 the
source, row 1 the target). Each directed edge carries its direction code ``0..8`` (``4`` is the
self-loop; ``code = 3*(dj+1) + (di+1)`` for the step from source to target).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

N_DIRECTIONS = 9
"""The 8 neighbour offsets and the self-loop."""
SELF_LOOP = 4


@dataclass(frozen=True)
class GridGraph:
    """A static graph over the kept cells of one grid.

    Attributes:
        shape: the grid's ``(ny, nx)``.
        cells: flat cell index of each node ``[N]`` (sorted).
        edge_index: ``[2, E]`` int64 (source, target) node indices.
        direction: ``[E]`` int64 direction codes (see the module docstring).
    """

    shape: tuple[int, int]
    cells: NDArray[np.int64]
    edge_index: NDArray[np.int64]
    direction: NDArray[np.int64]

    @property
    def n_nodes(self) -> int:
        """Number of nodes N."""
        return int(self.cells.size)

    @property
    def n_edges(self) -> int:
        """Number of directed edges E (self-loops included)."""
        return int(self.edge_index.shape[1])

    def node_mask(self) -> NDArray[np.bool_]:
        """``[C]`` True for cells that are nodes."""
        mask = np.zeros(self.shape[0] * self.shape[1], dtype=bool)
        mask[self.cells] = True
        return mask


def grid_graph(keep: NDArray[np.bool_]) -> GridGraph:
    """The graph of the cells where ``keep [ny, nx]`` is True (omitted cells lose their edges).

    Raises:
        ValueError: when no cell is kept.
    """
    keep = np.asarray(keep, dtype=bool)
    if keep.ndim != 2:
        raise ValueError(f"keep must be [ny, nx], got shape {keep.shape}")
    ny, nx = keep.shape
    cells = np.flatnonzero(keep)
    if cells.size == 0:
        raise ValueError("no cell is kept: the graph would be empty")
    node_of = np.full(keep.size, -1, dtype=np.int64)
    node_of[cells] = np.arange(cells.size)
    jj, ii = np.divmod(cells, nx)
    src, dst, code = [], [], []
    for dj in (-1, 0, 1):
        for di in (-1, 0, 1):
            j2, i2 = jj + dj, ii + di
            ok = (j2 >= 0) & (j2 < ny) & (i2 >= 0) & (i2 < nx)
            target = np.full(cells.size, -1, dtype=np.int64)
            target[ok] = node_of[j2[ok] * nx + i2[ok]]
            ok &= target >= 0
            src.append(np.flatnonzero(ok))
            dst.append(target[ok])
            code.append(np.full(int(ok.sum()), 3 * (dj + 1) + (di + 1)))
    s, d, c = np.concatenate(src), np.concatenate(dst), np.concatenate(code)
    order = np.lexsort((s, d))  # by target, then source: a stable, readable layout
    return GridGraph(
        (ny, nx), cells.astype(np.int64), np.stack([s[order], d[order]]), c[order].astype(np.int64)
    )
