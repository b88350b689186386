"""The bilinear sampler: exact on bilinear fields, clamped off the grid, one answer per form."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from heatfleet.grid import GridSpec
from heatfleet.lattice import blend, gradient, locate, sample, value_and_gradient, value_at
from heatfleet.sim.kernel import field_values

GRID = GridSpec(x0=-2.0, y0=1.0, cell=0.5, nx=8, ny=6)


def _corner_field(fn) -> np.ndarray:  # type: ignore[no-untyped-def]
    """``fn(x, y)`` on the grid's corners ``[ny+1, nx+1]``."""
    xs = GRID.x0 + GRID.cell * np.arange(GRID.nx + 1)
    ys = GRID.y0 + GRID.cell * np.arange(GRID.ny + 1)
    return fn(*np.meshgrid(xs, ys))


def _bilinear(x, y):  # type: ignore[no-untyped-def]
    return 1.5 + 2.0 * x - 0.5 * y + 0.25 * x * y


@settings(max_examples=60, deadline=None)
@given(st.floats(GRID.x0, GRID.x1), st.floats(GRID.y0, GRID.y1))
def test_exact_on_a_bilinear_field(x: float, y: float) -> None:
    field = _corner_field(_bilinear)
    assert float(sample(field, GRID, np.array(x), np.array(y))) == pytest.approx(_bilinear(x, y))
    value, gx, gy = value_and_gradient(field, GRID, x, y)
    assert value == pytest.approx(_bilinear(x, y))
    # inside a cell the blend of a bilinear field is the field itself, so is its gradient
    assert gx == pytest.approx(2.0 + 0.25 * y)
    assert gy == pytest.approx(-0.5 + 0.25 * x)


def test_off_the_grid_takes_the_nearest_grid_point() -> None:
    field = _corner_field(_bilinear)
    x1, y1 = GRID.x1, GRID.y1
    far = sample(field, GRID, np.array([x1 + 3.0, GRID.x0 - 1.0]), np.array([y1 + 1.0, 0.0]))
    np.testing.assert_allclose(far, [_bilinear(x1, y1), _bilinear(GRID.x0, GRID.y0)])
    assert locate.py_func(100.0, -100.0, GRID.x0, GRID.y0, GRID.cell, GRID.nx, GRID.ny) == (
        GRID.nx - 1,
        0,
        1.0,
        0.0,
    )


def test_off_the_grid_is_clamped_not_extrapolated() -> None:
    """Every form clamps the fractions to [0, 1]: a point off the grid takes the border's value
    and gradient, where the samplers before this module extrapolated the border cell."""
    field = _corner_field(_bilinear)
    x, y = GRID.x1 + 0.3, GRID.y0 + 1.3  # right of the grid, inside a row
    border = _bilinear(GRID.x1, y)
    extrapolated = _bilinear(x, y)  # what extrapolation gives (exact on a bilinear field)
    assert abs(border - extrapolated) > 0.5
    value, gx, gy = value_and_gradient(field, GRID, x, y)
    assert value == pytest.approx(border) and value_at(field, GRID, x, y) == value
    assert float(sample(field, GRID, np.array(x), np.array(y))) == value
    assert (gx, gy) == pytest.approx((2.0 + 0.25 * y, -0.5 + 0.25 * GRID.x1))
    compiled = field_values(field[None], np.zeros(1, dtype=np.int64), np.array([[x, y]]),
                            np.zeros(1, dtype=np.int64), GRID.x0, GRID.y0, GRID.cell)  # fmt: skip
    assert compiled[0] == value
    # below and left of the grid: the corner's value
    assert value_at(field, GRID, GRID.x0 - 2.0, GRID.y0 - 0.1) == pytest.approx(
        _bilinear(GRID.x0, GRID.y0)
    )


def test_value_in_a_given_cell_and_next_to_unreachable_corners() -> None:
    field = _corner_field(_bilinear)
    x, y = GRID.x0 + 3 * GRID.cell, GRID.y0 + 2.5 * GRID.cell  # on the line between columns 2, 3
    assert value_at(field, GRID, x, y, (2, 2)) == pytest.approx(value_at(field, GRID, x, y))
    assert value_at(field, GRID, x, y, (2, 2)) == pytest.approx(_bilinear(x, y))
    field[2, 4] = np.inf  # a far corner of column 3's cell, weight 0 on the line
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # NaN and inf come without NumPy's warnings
        assert np.isnan(value_at(field, GRID, x, y))
        assert value_at(field, GRID, x, y, (2, 2)) == pytest.approx(_bilinear(x, y))
        assert np.isinf(value_at(field, GRID, x + 0.1, y))


def test_unreachable_corner_is_inf() -> None:
    field = _corner_field(_bilinear)
    field[2, 3] = np.inf
    x, y = GRID.x0 + 2.6 * GRID.cell, GRID.y0 + 1.5 * GRID.cell
    assert np.isinf(sample(field, GRID, np.array(x), np.array(y)))
    gx, gy = gradient(field, GRID, np.array(GRID.x0 + 0.1), np.array(GRID.y0 + 0.1))
    assert np.isfinite(gx) and np.isfinite(gy)


def test_compiled_python_and_array_forms_agree_bitwise() -> None:
    rng = np.random.default_rng(3)
    fields = rng.uniform(0, 10, (2, GRID.ny + 1, GRID.nx + 1))
    pos = np.c_[rng.uniform(-2.5, 2.5, 50), rng.uniform(0.5, 4.5, 50)]
    target = rng.integers(0, 2, 50)
    which = np.arange(50)
    compiled = field_values(fields, target, pos, which, GRID.x0, GRID.y0, GRID.cell)
    pairs = list(zip(target, pos, strict=True))
    arrays = np.array([float(sample(fields[t], GRID, p[0], p[1])) for t, p in pairs])
    scalar = np.array([value_and_gradient(fields[t], GRID, *p)[0] for t, p in pairs])
    alone = np.array([value_at(fields[t], GRID, *p) for t, p in pairs])
    assert np.array_equal(compiled, arrays) and np.array_equal(compiled, scalar)
    assert np.array_equal(compiled, alone)
    assert blend(1.0, 2.0, 3.0, 4.0, 0.25, 0.5) == blend.py_func(1.0, 2.0, 3.0, 4.0, 0.25, 0.5)
