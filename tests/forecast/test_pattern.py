"""The local-pattern reference: keys, conditional means, direction of motion, shrinkage."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pytest
from pydantic import ValidationError

from heatfleet.config import ForecastPatternConfig
from heatfleet.forecast.pattern import LocalPattern, neighbourhood_keys, prior_bins
from heatfleet.grid import GridSpec

GRID = GridSpec(0.0, 0.0, 1.0, 7, 5)


def spec(**kw: float) -> ForecastPatternConfig:
    base: dict[str, float] = {"frames": 2, "radius": 1, "prior_bins": 3, "shrink": 2.0, "stride": 1}
    return ForecastPatternConfig.model_validate({**base, **kw})


def brute_keys(occ: np.ndarray, grid: GridSpec, r: int) -> np.ndarray:
    """Key bits cell by cell, frame by frame, offset by offset."""
    n, frames, _ = occ.shape
    g = occ.reshape(n, frames, grid.ny, grid.nx)
    out = np.zeros((n, grid.n_cells), dtype=np.int64)
    for b in range(n):
        for y in range(grid.ny):
            for x in range(grid.nx):
                key = 0
                for f in range(frames):
                    for dy in range(-r, r + 1):
                        for dx in range(-r, r + 1):
                            yy, xx = y + dy, x + dx
                            on = 0 <= yy < grid.ny and 0 <= xx < grid.nx and g[b, f, yy, xx]
                            key = 2 * key + int(on)
                out[b, y * grid.nx + x] = key
    return out


@pytest.mark.parametrize("radius,frames", [(0, 1), (1, 2), (2, 1)])
def test_keys_match_cell_by_cell_bits(radius: int, frames: int) -> None:
    occ = np.random.default_rng(radius).random((3, frames, GRID.n_cells)) < 0.3
    assert np.array_equal(neighbourhood_keys(occ, GRID, radius), brute_keys(occ, GRID, radius))


def test_prior_bins_split_the_occupied_cells_in_quantiles() -> None:
    prior = np.r_[np.zeros(4), np.linspace(0.01, 0.9, 30)]
    bins = prior_bins(prior, 3)
    assert np.all(bins[:4] == 0)
    assert sorted(np.bincount(bins[4:])[1:].tolist()) == [10, 10, 10]
    assert np.all(np.diff(bins[4:]) >= 0)  # monotone in the prior
    assert np.all(prior_bins(np.zeros(5), 3) == 0)


def test_beliefs_are_the_training_conditional_means_when_barely_shrunk() -> None:
    rng = np.random.default_rng(3)
    run = (rng.random((60, GRID.n_cells)) < 0.25).astype(np.uint16)
    prior = (run > 0).mean(axis=0)
    s = spec(shrink=1e-9)
    table = LocalPattern.fit([run], GRID, prior, 3, s)
    occ = run > 0
    keys = brute_keys(np.stack([occ[:-1], occ[1:]], axis=1), GRID, 1) * 4 + prior_bins(prior, 3)
    seen: dict[int, list[np.ndarray]] = defaultdict(list)
    for t in range(1, 60 - 3):  # key at frame t, targets t+1 … t+3
        for c in range(GRID.n_cells):
            seen[int(keys[t - 1, c])].append(occ[t + 1 : t + 4, c])
    history = run[None, 40:42]
    pred = table.predict(history)[0]
    for c in range(GRID.n_cells):
        expected = np.mean(seen[int(keys[40, c])], axis=0)
        np.testing.assert_allclose(pred[:, c], expected, atol=1e-6)


def walker_run(steps: int, east: bool) -> np.ndarray:
    """One worker walking along the middle row, one cell a second, wrapping at the end."""
    run = np.zeros((steps, GRID.ny, GRID.nx), dtype=np.uint16)
    for t in range(steps):
        x = t % GRID.nx
        run[t, 2, x if east else GRID.nx - 1 - x] = 1
    return run.reshape(steps, -1)


@pytest.mark.parametrize("east", [True, False])
def test_knows_the_direction_a_walker_comes_from(east: bool) -> None:
    run = walker_run(400, east)
    prior = (run > 0).mean(axis=0)
    table = LocalPattern.fit([run], GRID, prior, 2, spec())
    history = walker_run(5, east)[None, 2:4]  # the walker now at column 3, from 2 / from 4
    pred = table.predict(history)[0].reshape(2, GRID.ny, GRID.nx)
    step = 1 if east else -1
    assert pred[0, 2, 3 + step] > 0.95  # one second on: the next cell ahead
    assert pred[0, 2, 3] < 0.05 and pred[0, 2, 3 - step] < 0.05  # here and behind: empty
    assert pred[1, 2, 3 + step] < 0.05  # two seconds on, the walker has passed it
    # (two cells ahead lies beyond the 3x3 neighbourhood: the table cannot see it coming)
    assert pred[0, 0].max() < 0.05  # off its row: the prior (never occupied) and empty keys


def test_an_unseen_key_gives_the_prior() -> None:
    run = walker_run(100, True)
    prior = np.full(GRID.n_cells, 0.2)
    table = LocalPattern.fit([run], GRID, prior, 1, spec())
    crowd = np.ones((1, 2, GRID.n_cells), dtype=np.uint16)  # never seen in training
    np.testing.assert_allclose(table.predict(crowd), 0.2)


def test_bad_input_is_refused() -> None:
    run = walker_run(30, True)
    table = LocalPattern.fit([run], GRID, (run > 0).mean(axis=0), 2, spec())
    with pytest.raises(ValueError, match=r"must be \[B, Q >= 2, 35\]"):
        table.predict(np.zeros((1, 1, GRID.n_cells)))
    with pytest.raises(ValueError, match="no run has more than 32 frames"):
        LocalPattern.fit([run], GRID, np.zeros(GRID.n_cells), 30, spec())
    with pytest.raises(ValidationError, match="needs 100 bits, more than 62"):
        spec(frames=2, radius=3)
