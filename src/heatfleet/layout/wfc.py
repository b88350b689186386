"""Wave Function Collapse, overlapping model (Gumin 2016; STAR D5.8 §3.4), compiled with numba.

The sample bitmap (colour indices ``[SY, SX]``, row 0 at the top as in the picture) is cut into
every N×N pattern (wrapping when the input is periodic) and its symmetries; patterns are
weighted by how often they occur. The output wave holds, per cell, the patterns still possible;
the solver repeatedly observes one cell (by the chosen heuristic) and propagates with
*compatible counts* as in fast-wfc: for each cell, pattern and direction, the number of patterns
in the neighbour that still support it; when a count drops to zero the pattern is banned. This is
O(1) per (ban, supporting pattern) instead of re-checking whole neighbourhoods.

Output semantics match the reference implementation: a periodic output wraps; a non-periodic
``MX × MY`` output has ``(MX-N+1) × (MY-N+1)`` pattern cells and its last N-1 columns and rows
are drawn from the patterns of the last cells. ``ground`` forces the input's last pattern (the
bottom row of a ground sample) onto the bottom row of cells and bans it everywhere else.
*Fixed cells* (given colours at given pixels) ban every pattern that disagrees with them before
the first observation.

:func:`solve` works on any wave of cells × patterns with a propagator (:class:`Rules`): the
simple tiled model (:mod:`heatfleet.layout.tiled`) runs on it too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

Heuristic = Literal["entropy", "mrv", "scanline"]
ENTROPY, MRV, SCANLINE = 0, 1, 2
"""Observation heuristics: least entropy, fewest remaining patterns, first undecided cell."""
HEURISTICS: dict[str, int] = {"entropy": ENTROPY, "mrv": MRV, "scanline": SCANLINE}
COMPLETE, STEP_LIMIT, CONTRADICTION = 1, 0, -1
"""Outcomes of one attempt: every cell decided, the observation limit reached, a cell left
without patterns."""
DX = np.array([-1, 0, 1, 0], dtype=np.int64)
DY = np.array([0, 1, 0, -1], dtype=np.int64)
"""Offsets of the four directions: left, down a row, right, up a row (row 0 at the top)."""
OPPOSITE = np.array([2, 3, 0, 1], dtype=np.int64)
"""The direction opposite each direction."""


class WFCError(ValueError):
    """Bad WFC parameters or sample (the message names the parameter)."""


class WFCContradiction(RuntimeError):
    """Every attempt ran into a contradiction; the message says how many and where."""

    def __init__(self, attempts: int, where: list[tuple[int, int, int]]) -> None:
        self.attempts = attempts
        self.where = where
        last = ", ".join(f"seed {s}: cell ({x}, {y})" for s, x, y in where[-3:])
        super().__init__(f"WFC failed {attempts} attempt(s) with contradictions (last: {last})")


@dataclass(frozen=True)
class Patterns:
    """The N×N patterns of a sample.

    Attributes:
        n: pattern size.
        patterns: colour indices ``[T, N*N]`` (row-major, row 0 at the top).
        weights: occurrence counts ``[T]`` (float64).
        propagator: CSR of compatible patterns: ``prop_data[prop_start[d, t] : prop_start[d, t+1]]``
            are the patterns allowed at offset direction ``d`` from pattern ``t``.
    """

    n: int
    patterns: NDArray[np.int64]
    weights: NDArray[np.float64]
    prop_start: NDArray[np.int64]
    prop_data: NDArray[np.int64]

    @property
    def count(self) -> int:
        """Number of distinct patterns T."""
        return int(self.patterns.shape[0])


def symmetries(p: NDArray[np.int64]) -> list[NDArray[np.int64]]:
    """The 8 variants in the reference order: p, reflect, rotate, reflect, … ."""
    out = [p, p[:, ::-1]]
    r = p
    for _ in range(3):
        r = np.rot90(r, k=1)  # the reference's rotate: new[y][x] = old[x][N-1-y]
        out.extend([r, r[:, ::-1]])
    return out


def extract_patterns(
    sample: NDArray[np.integer], n: int, periodic_input: bool, symmetry: int
) -> Patterns:
    """Cut a sample into weighted N×N patterns with their compatibility propagator.

    Args:
        sample: colour indices ``[SY, SX]``.
        n: pattern size (2–5).
        periodic_input: patterns wrap around the sample's edges.
        symmetry: how many of the 8 dihedral variants to add (1, 2, 4 or 8).
    """
    picture = np.asarray(sample, dtype=np.int64)
    if picture.ndim != 2 or picture.size == 0:
        raise WFCError(f"sample must be a non-empty 2-D picture, got shape {picture.shape}")
    sy, sx = picture.shape
    if symmetry not in (1, 2, 4, 8):
        raise WFCError(f"symmetry must be 1, 2, 4 or 8, got {symmetry}")
    if not 2 <= n <= 5:
        raise WFCError(f"n must be 2..5, got {n}")
    if n > sx or n > sy:
        raise WFCError(f"n={n} is larger than the {sx}×{sy} sample")
    patterns, weights = _count_patterns(picture, n, periodic_input, symmetry)
    starts, data = _propagator(patterns.reshape(-1, n, n))
    return Patterns(n, patterns, weights, starts, data)


def _count_patterns(
    sample: NDArray[np.int64], n: int, periodic_input: bool, symmetry: int
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """The distinct N×N patterns ``[T, N*N]`` in order of first occurrence (with their
    symmetry variants) and how often each occurs ``[T]``."""
    sy, sx = sample.shape
    ymax = sy if periodic_input else sy - n + 1
    xmax = sx if periodic_input else sx - n + 1
    index: dict[bytes, int] = {}
    pats: list[NDArray[np.int64]] = []
    weights: list[float] = []
    rows = np.arange(n)
    for y in range(ymax):
        for x in range(xmax):
            p = sample[np.ix_((y + rows) % sy, (x + rows) % sx)]
            for variant in symmetries(p)[:symmetry]:
                key = np.ascontiguousarray(variant).tobytes()
                k = index.get(key)
                if k is None:
                    index[key] = len(pats)
                    pats.append(np.ascontiguousarray(variant).reshape(-1))
                    weights.append(1.0)
                else:
                    weights[k] += 1.0
    return np.stack(pats), np.asarray(weights)


def _propagator(grids: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """CSR ``(starts [4, T+1], data)`` of the patterns ``[T, N, N]`` that agree with each
    pattern where they overlap when shifted one cell in each direction."""
    t, n = grids.shape[0], grids.shape[1]
    starts = np.zeros((4, t + 1), dtype=np.int64)
    data: list[NDArray[np.int64]] = []
    offset = 0
    for d in range(4):
        dx, dy = int(DX[d]), int(DY[d])
        ys = slice(max(dy, 0), min(dy + n, n))
        xs = slice(max(dx, 0), min(dx + n, n))
        ys2 = slice(max(dy, 0) - dy, min(dy + n, n) - dy)
        xs2 = slice(max(dx, 0) - dx, min(dx + n, n) - dx)
        a = grids[:, ys, xs].reshape(t, -1)
        b = grids[:, ys2, xs2].reshape(t, -1)
        agree = (a[:, None, :] == b[None, :, :]).all(axis=2)  # [t1, t2]
        for t1 in range(t):
            ok = np.flatnonzero(agree[t1])
            data.append(ok)
            starts[d, t1] = offset
            offset += ok.size
        starts[d, t] = offset
    return starts, np.concatenate(data).astype(np.int64)


class Rules(NamedTuple):
    """What the solver reads: pattern weights, the propagator and the wave's shape."""

    weights: NDArray[np.float64]
    """``[T]`` pattern weights."""
    wlogw: NDArray[np.float64]
    """``[T]`` ``w log w`` of the weights (for the entropies)."""
    prop_start: NDArray[np.int64]
    """``[4, T+1]`` CSR offsets of the propagator (see :class:`Patterns`)."""
    prop_data: NDArray[np.int64]
    mx: int
    my: int
    periodic: bool


class _State(NamedTuple):
    """The solver's state: the wave and what the propagation and heuristics keep per cell."""

    wave: NDArray[np.bool_]
    """``[cells, T]`` whether pattern ``t`` is still possible at a cell."""
    compatible: NDArray[np.int32]
    """``[cells, T, 4]`` patterns of the neighbour in direction ``d`` that still support it."""
    sums_ones: NDArray[np.int64]
    """``[cells]`` patterns still possible."""
    sums_w: NDArray[np.float64]
    """``[cells]`` their summed weights."""
    sums_wlogw: NDArray[np.float64]
    """``[cells]`` their summed ``w log w``."""
    entropies: NDArray[np.float64]
    """``[cells]`` Shannon entropy of the weights still possible."""
    stack: NDArray[np.int64]
    """``[cells*T, 2]`` bans ``(cell, pattern)`` waiting to be propagated."""
    top: NDArray[np.int64]
    """``[1]`` the stack's size."""


@numba.njit(cache=True)
def wlogw(weights: NDArray[np.float64]) -> NDArray[np.float64]:
    """``w log w`` per pattern, with numba's ``log`` (NumPy's may differ in the last bit)."""
    return weights * np.log(weights)


@numba.njit(cache=True)
def _new_state(wave: NDArray[np.bool_], rules: Rules) -> _State:
    """The state of an untouched wave of ``wave``'s shape (its bans not yet applied)."""
    n_cells, t_count = wave.shape
    compatible = np.zeros((n_cells, t_count, 4), dtype=np.int32)
    prop_start = rules.prop_start
    for t in range(t_count):
        for d in range(4):
            opp = OPPOSITE[d]
            c = prop_start[opp, t + 1] - prop_start[opp, t]
            for i in range(n_cells):
                compatible[i, t, d] = c
    w, wlogw = rules.weights, rules.wlogw
    return _State(
        wave,
        compatible,
        np.full(n_cells, t_count, dtype=np.int64),
        np.full(n_cells, w.sum()),
        np.full(n_cells, wlogw.sum()),
        np.full(n_cells, math.log(w.sum()) - wlogw.sum() / w.sum()),
        np.zeros((n_cells * t_count, 2), dtype=np.int64),
        np.zeros(1, dtype=np.int64),
    )


@numba.njit(cache=True)
def _ban(s: _State, rules: Rules, i: int, t: int) -> None:
    """Remove pattern ``t`` from cell ``i``, update the cell's sums and push the ban."""
    s.wave[i, t] = False
    for d in range(4):
        s.compatible[i, t, d] = 0
    k = s.top[0]
    s.stack[k, 0] = i
    s.stack[k, 1] = t
    s.top[0] = k + 1
    s.sums_ones[i] -= 1
    s.sums_w[i] -= rules.weights[t]
    s.sums_wlogw[i] -= rules.wlogw[t]
    w = s.sums_w[i]
    s.entropies[i] = math.log(w) - s.sums_wlogw[i] / w if w > 0 else 0.0


@numba.njit(cache=True)
def _ban_given(s: _State, rules: Rules) -> int:
    """Push the bans the wave came with (fixed cells) like any ban; returns a cell left
    without patterns, or -1."""
    wave, sums_ones = s.wave, s.sums_ones
    n_cells, t_count = wave.shape
    for i in range(n_cells):
        for t in range(t_count):
            if not wave[i, t]:
                wave[i, t] = True
                _ban(s, rules, i, t)
                if sums_ones[i] == 0:
                    return i
    return -1


@numba.njit(cache=True)
def _ban_ground(s: _State, rules: Rules) -> int:
    """Force the last pattern onto the bottom row of cells and ban it everywhere else;
    returns a cell left without patterns, or -1."""
    mx, my = rules.mx, rules.my
    wave, sums_ones = s.wave, s.sums_ones
    last = wave.shape[1] - 1
    for x in range(mx):
        i = x + (my - 1) * mx
        for t in range(last):
            if wave[i, t]:
                _ban(s, rules, i, t)
        for y in range(my - 1):
            i = x + y * mx
            if wave[i, last]:
                _ban(s, rules, i, last)
    for i in range(wave.shape[0]):
        if sums_ones[i] == 0:
            return i
    return -1


@numba.njit(cache=True, inline="always")
def _neighbour(mx: int, my: int, periodic: bool, i: int, d: int) -> int:
    """The cell next to ``i`` in direction ``d`` of an ``mx × my`` wave (wrapping when
    periodic), or -1 off the wave."""
    x = i % mx + DX[d]
    y = i // mx + DY[d]
    if periodic:
        x = (x + mx) % mx
        y = (y + my) % my
    elif x < 0 or y < 0 or x >= mx or y >= my:
        return -1
    return int(x + y * mx)


@numba.njit(cache=True)
def _propagate(s: _State, rules: Rules) -> int:
    """Propagate the bans on the stack; returns the cell of a contradiction, or -1.

    The arrays are taken out of the records once, before the loop (numba counts a reference
    each time it takes one out of a tuple), as in the other loops of the solver; :func:`_ban`
    still takes the records (it would take ten arrays), once per ban.
    """
    top, stack, compatible, sums_ones = s.top, s.stack, s.compatible, s.sums_ones
    prop_start, prop_data = rules.prop_start, rules.prop_data
    mx, my, periodic = rules.mx, rules.my, rules.periodic
    while top[0] > 0:
        top[0] -= 1
        i1 = stack[top[0], 0]
        t1 = stack[top[0], 1]
        for d in range(4):
            i2 = _neighbour(mx, my, periodic, i1, d)
            if i2 < 0:
                continue
            for k in range(prop_start[d, t1], prop_start[d, t1 + 1]):
                t2 = prop_data[k]
                compatible[i2, t2, d] -= 1
                if compatible[i2, t2, d] == 0:
                    _ban(s, rules, i2, t2)
                    if sums_ones[i2] == 0:
                        return i2
    return -1


@numba.njit(cache=True)
def _observe_next(s: _State, heuristic: int, scan: NDArray[np.int64]) -> int:
    """The cell to observe: the first undecided one (scanline, from ``scan[0]`` on), else the
    undecided one of least entropy or fewest patterns (ties broken by tiny noise); -1 when
    every cell is decided."""
    sums_ones, entropies = s.sums_ones, s.entropies
    n_cells = sums_ones.shape[0]
    if heuristic == SCANLINE:
        while scan[0] < n_cells:
            if sums_ones[scan[0]] > 1:
                return int(scan[0])
            scan[0] += 1
        return -1
    node = -1
    best = 1e300
    for i in range(n_cells):
        r = sums_ones[i]
        if r > 1:
            e = entropies[i] if heuristic == ENTROPY else float(r)
            if e <= best:
                noise = 1e-6 * np.random.random()  # noqa: NPY002
                if e + noise < best:
                    best = e + noise
                    node = i
    return node


@numba.njit(cache=True)
def _collapse(s: _State, rules: Rules, node: int) -> None:
    """Draw one of the cell's patterns by weight and ban the others."""
    wave, weights = s.wave, rules.weights
    t_count = wave.shape[1]
    total = 0.0
    for t in range(t_count):
        if wave[node, t]:
            total += weights[t]
    threshold = np.random.random() * total  # noqa: NPY002
    chosen = -1
    acc = 0.0
    for t in range(t_count):
        if wave[node, t]:
            acc += weights[t]
            chosen = t
            if acc >= threshold:
                break
    for t in range(t_count):
        if wave[node, t] and t != chosen:
            _ban(s, rules, node, t)


@numba.njit(cache=True)
def solve(
    wave: NDArray[np.bool_], rules: Rules, heuristic: int, seed: int, limit: int, ground: bool
) -> tuple[int, int, int]:
    """Run WFC on a prepared wave (fixed-cell bans already applied), as mxgmn's ``Model.Run``:
    observe → propagate until every cell is decided.

    Returns:
        ``(status, cell, steps)``: :data:`COMPLETE`, :data:`STEP_LIMIT` (``limit`` observations
        made), or :data:`CONTRADICTION` at ``cell``.
    """
    np.random.seed(seed)  # noqa: NPY002 (numba compiles the legacy API only; per-call state)
    s = _new_state(wave, rules)
    bad = _ban_given(s, rules)
    if bad < 0 and ground:
        bad = _ban_ground(s, rules)
    if bad >= 0:
        return CONTRADICTION, bad, 0
    bad = _propagate(s, rules)
    if bad >= 0:
        return CONTRADICTION, bad, 0
    steps = 0
    scan = np.zeros(1, dtype=np.int64)
    while limit < 0 or steps < limit:
        node = _observe_next(s, heuristic, scan)
        if node < 0:
            return COMPLETE, -1, steps
        _collapse(s, rules, node)
        bad = _propagate(s, rules)
        steps += 1
        if bad >= 0:
            return CONTRADICTION, bad, steps
    undecided = (s.sums_ones > 1).any()
    return (STEP_LIMIT if undecided else COMPLETE), -1, steps


@dataclass(frozen=True)
class WFCResult:
    """A generated picture.

    Attributes:
        image: colour indices ``[height, width]`` (row 0 at the top); -1 where the step limit
            left a cell undecided.
        complete: whether every cell was decided.
        seed: the seed of the attempt that succeeded.
        attempts: attempts made (1 + contradictions).
        steps: observations of the successful attempt.
    """

    image: NDArray[np.int64]
    complete: bool
    seed: int
    attempts: int
    steps: int


class OverlappingWFC:
    """The overlapping model for one sample and parameter set; :meth:`run` makes pictures."""

    def __init__(
        self,
        sample: NDArray[np.integer],
        n: int = 3,
        width: int = 48,
        height: int = 48,
        periodic_input: bool = True,
        periodic: bool = False,
        symmetry: int = 8,
        ground: bool = False,
        heuristic: Heuristic = "entropy",
    ) -> None:  # the reference's parameters (samples.xml attributes), one keyword each
        for name, v in (("width", width), ("height", height)):
            if not isinstance(v, int) or v <= 0:
                raise WFCError(f"{name} must be a positive integer, got {v!r}")
        if heuristic not in HEURISTICS:
            raise WFCError(f"heuristic must be one of {', '.join(HEURISTICS)}, got {heuristic!r}")
        if not periodic and (width < n or height < n):
            raise WFCError(f"a non-periodic output must be at least n={n} wide and high")
        self.sample = np.asarray(sample, dtype=np.int64)
        self.n = n
        self.width = width
        self.height = height
        self.periodic = periodic
        self.ground = ground
        self.heuristic = heuristic
        self.patterns = extract_patterns(self.sample, n, periodic_input, symmetry)
        self.mx = width if periodic else width - n + 1
        self.my = height if periodic else height - n + 1

    def _initial_wave(self, fixed: NDArray[np.integer] | None) -> NDArray[np.bool_]:
        t = self.patterns.count
        wave = np.ones((self.mx * self.my, t), dtype=np.bool_)
        if fixed is None:
            return wave
        fixed = np.asarray(fixed)
        if fixed.shape != (self.height, self.width):
            raise WFCError(
                f"fixed must have the output's shape {(self.height, self.width)}, got {fixed.shape}"
            )
        n = self.n
        pats = self.patterns.patterns
        ys, xs = np.nonzero(fixed >= 0)
        for y, x in zip(ys.tolist(), xs.tolist(), strict=True):
            colour = fixed[y, x]
            for oy in range(n):
                for ox in range(n):
                    wx, wy = x - ox, y - oy
                    if self.periodic:
                        wx %= self.mx
                        wy %= self.my
                    elif not (0 <= wx < self.mx and 0 <= wy < self.my):
                        continue
                    wave[wx + wy * self.mx] &= pats[:, ox + oy * n] == colour
        return wave

    def _render(self, wave: NDArray[np.bool_]) -> NDArray[np.int64]:
        n = self.n
        pats = self.patterns.patterns
        chosen = np.where(wave.sum(axis=1) == 1, wave.argmax(axis=1), -1)
        img = np.full((self.height, self.width), -1, dtype=np.int64)
        for y in range(self.height):
            dy = 0 if (self.periodic or y < self.my) else y - self.my + 1
            for x in range(self.width):
                dx = 0 if (self.periodic or x < self.mx) else x - self.mx + 1
                wy = (y - dy) % self.my
                wx = (x - dx) % self.mx
                t = chosen[wx + wy * self.mx]
                if t >= 0:
                    img[y, x] = pats[t, dx + dy * n]
        return img

    def run(
        self,
        seed: int = 0,
        max_attempts: int = 10,
        limit: int = -1,
        fixed: NDArray[np.integer] | None = None,
    ) -> WFCResult:
        """Generate a picture, retrying with seeds ``seed, seed+1, …`` after contradictions.

        Args:
            seed: the first attempt's seed.
            max_attempts: how many seeds to try (>= 1).
            limit: most observations per attempt (-1: until done).
            fixed: colour index per output pixel ``[height, width]``, -1 where free.

        Raises:
            WFCContradiction: when all ``max_attempts`` attempts contradicted.
            WFCError: for bad parameters or fixed cells no pattern can satisfy.
        """
        if max_attempts < 1:
            raise WFCError(f"max_attempts must be >= 1, got {max_attempts}")
        p = self.patterns
        start = self._initial_wave(fixed)
        empty = np.flatnonzero(~start.any(axis=1))
        if empty.size:
            i = int(empty[0])
            raise WFCError(
                f"fixed cells admit no pattern at wave cell ({i % self.mx}, {i // self.mx})"
            )
        rules = Rules(
            p.weights,
            wlogw(p.weights),
            p.prop_start,
            p.prop_data,
            self.mx,
            self.my,
            self.periodic,
        )
        tries = Tries(seed, max_attempts, limit, self.heuristic)
        wave, attempt = solve_with_retries(start, rules, tries, self.ground)
        return WFCResult(self._render(wave), attempt.complete, attempt.seed, attempt.attempts,
                         attempt.steps)  # fmt: skip


class Tries(NamedTuple):
    """How a model tries: the first seed, how many seeds, the most observations an attempt
    makes (-1: no limit) and the observation heuristic."""

    seed: int
    max_attempts: int
    limit: int
    heuristic: Heuristic


class Attempt(NamedTuple):
    """The attempt that did not contradict: its seed, how many were made, whether it decided
    every cell and its observations."""

    seed: int
    attempts: int
    complete: bool
    steps: int


def solve_with_retries(
    start: NDArray[np.bool_], rules: Rules, tries: Tries, ground: bool = False
) -> tuple[NDArray[np.bool_], Attempt]:
    """:func:`solve` on copies of the wave ``start`` ``[cells, T]`` with seeds ``seed, seed+1,
    …`` until one does not contradict; returns its wave and how it went.

    Raises:
        WFCContradiction: when all ``max_attempts`` attempts contradicted (with where).
    """
    heuristic = HEURISTICS[tries.heuristic]
    failures: list[tuple[int, int, int]] = []
    for k in range(tries.max_attempts):
        wave = start.copy()
        seed = tries.seed + k
        status, cell, steps = solve(wave, rules, heuristic, seed, tries.limit, ground)
        if status != CONTRADICTION:
            return wave, Attempt(seed, k + 1, status == COMPLETE, int(steps))
        failures.append((seed, int(cell) % rules.mx, int(cell) // rules.mx))
    raise WFCContradiction(tries.max_attempts, failures)


def windows(image: NDArray[np.integer], n: int, periodic: bool) -> NDArray[np.int64]:
    """Every N×N window of a picture as rows ``[W, N*N]`` (wrapping when periodic)."""
    h, w = image.shape
    ys = range(h) if periodic else range(h - n + 1)
    xs = range(w) if periodic else range(w - n + 1)
    r = np.arange(n)
    out = [image[np.ix_((y + r) % h, (x + r) % w)].reshape(-1) for y in ys for x in xs]
    return np.asarray(out, dtype=np.int64)
