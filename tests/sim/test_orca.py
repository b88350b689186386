"""ORCA against RVO2 (pyrvo): the same algorithm gives the same velocities."""

from __future__ import annotations

import numpy as np
import pytest

from heatfleet.sim.orca import orca_velocities

pyrvo = pytest.importorskip("pyrvo", reason="pyrvo (RVO2) is the dev-only conformance peer")


def _rvo2(pos, vel, pref, r, ms, nd, mn, th, dt):  # type: ignore[no-untyped-def]
    sim = pyrvo.RVOSimulator(dt, nd, mn, th, 2.0, r, ms)
    for k in range(len(pos)):
        sim.add_agent(pos[k].tolist())
        sim.set_agent_velocity(k, vel[k].tolist())
        sim.set_agent_pref_velocity(k, pref[k].tolist())
    sim.do_step()
    return np.array([sim.get_agent_velocity(k).to_tuple() for k in range(len(pos))])


def test_agent_velocities_match_rvo2_on_random_states() -> None:
    rng = np.random.default_rng(0)
    diffs = []
    states = 0
    while states < 1200:
        n = int(rng.integers(2, 30))
        spread = float(rng.choice([2.0, 5.0, 10.0]))  # crowded states overlap: the dt branch
        pos = rng.uniform(-spread, spread, (n, 2))
        vel = rng.uniform(-1.5, 1.5, (n, 2))
        pref = rng.uniform(-2, 2, (n, 2))
        params = {
            "r": float(rng.uniform(0.2, 0.4)),
            "ms": float(rng.uniform(1.0, 2.0)),
            "nd": float(rng.uniform(2, 8)),
            "mn": int(rng.integers(1, 12)),
            "th": float(rng.uniform(0.5, 4)),
            "dt": float(rng.choice([0.05, 0.1, 0.25])),
        }
        ref = _rvo2(pos, vel, pref, **params)
        ours = orca_velocities(
            pos,
            vel,
            pref,
            np.full(n, params["r"]),
            np.full(n, params["ms"]),
            params["nd"],
            params["mn"],
            params["th"],
            params["dt"],
        )
        diffs.extend(np.hypot(*(ours - ref).T))
        states += n
    d = np.asarray(diffs)
    # RVO2 computes in float32: agreement to its rounding, not merely "similar"
    assert np.median(d) < 1e-6 and np.percentile(d, 99) < 2e-5 and d.max() < 1e-3, (
        np.median(d),
        np.percentile(d, 99),
        d.max(),
    )


def test_head_on_agents_pass_each_other() -> None:
    pos = np.array([[-3.0, 0.0], [3.0, 0.01]])
    pref = np.array([[1.0, 0.0], [-1.0, 0.0]])
    vel = pref.copy()
    for _ in range(60):
        vel = orca_velocities(pos, vel, pref, np.full(2, 0.3), np.full(2, 1.2), 5.0, 10, 2.0, 0.1)
        pos = pos + 0.1 * vel
        assert np.hypot(*(pos[0] - pos[1])) > 0.6 - 1e-6
    assert pos[0, 0] > 2.0 and pos[1, 0] < -2.0  # they got past each other
