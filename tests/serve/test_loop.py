"""The live loop in process: forecasts with the unobserved rule, the live cost map, plans
with their expected exposure, dispatch and commands that bring a robot through a task."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest

from heatfleet.errors import ConfigError, InputError
from heatfleet.fleet.tasks import Task
from heatfleet.lattice import sample
from heatfleet.serve.cameras import Camera, write_cameras
from heatfleet.serve.service import LiveService, Rejected
from tests.serve.conftest import site_config, write_site


@pytest.fixture
def service(tmp_path: Path) -> LiveService:
    write_site(tmp_path)
    return LiveService(site_config(), tmp_path)


def feed(svc: LiveService, t: int, people: list[tuple[float, float]]) -> None:
    """One second: both cameras report ``people`` (the ones they see), watermark t + 1."""
    for cam in svc.site.cameras:
        rows = [
            (float(t), x, y, k, 1.0)
            for k, (x, y) in enumerate(people)
            if cam.sees(np.array([x]), np.array([y]))[0]
        ]
        svc._take(svc.check(cam.name, rows, t + 1.0))


def test_forecast_cost_and_fields_every_second(service: LiveService) -> None:
    for t in range(4):
        feed(service, t, [(10.5, 10.5), (14.6, 5.5)])
    loop = service.loop
    assert loop.t == 3 and loop.beliefs is not None and loop.beliefs.shape == (12, 20, 30)
    assert loop.expected is not None and list(loop.expected.horizons) == list(range(1, 11))
    assert np.all(loop.cost >= service.site.layout.cost)
    assert loop.cost[10, 10] > loop.cost[10, 25]  # a worker stands at (10.5, 10.5)
    assert loop.fields is not None and loop.fields.shape == (2, 21, 31)
    assert service.counts["frames"] == 4


def test_unobserved_cells_take_the_prior(tmp_path: Path) -> None:
    write_site(tmp_path)
    write_cameras(tmp_path / "cams.yaml", [Camera("west", ((0, 0), (20, 0), (20, 20), (0, 20)))])
    svc = LiveService(site_config("serve.cameras.file=cams.yaml"), tmp_path)
    for t in range(3):
        feed(svc, t, [(5.5, 5.5)])
    f, b = svc.loop.frame, svc.loop.beliefs
    assert f is not None and b is not None
    xs, _ = svc.site.layout.grid.cell_centers()
    assert np.array_equal(f.unobserved, xs > 20)
    blind = b[:, f.unobserved]
    assert np.allclose(blind, np.broadcast_to(svc.site.prior[f.unobserved], blind.shape))
    assert (svc.site.prior[f.unobserved] > 0).any()
    assert svc.loop.expected is not None and svc.loop.expected.occupancy[
        0, 10, 25
    ] == pytest.approx(0.2)


def test_a_plan_prices_the_workers_on_its_way(service: LiveService) -> None:
    feed(service, 0, [])
    empty = service.loop.plan((3.5, 10.5), (26.5, 10.5))
    for t in range(1, 4):
        feed(service, t, [(x + 0.5, 10.5) for x in range(8, 22, 2)])
    busy = service.loop.plan((3.5, 10.5), (26.5, 10.5))
    assert np.allclose(empty.waypoints[[0, -1]], [[3.5, 10.5], [26.5, 10.5]])
    assert empty.expected_exposure == 0 and busy.expected_exposure >= 0
    assert busy.length_m > empty.length_m  # it goes around the row of workers
    with pytest.raises(ValueError, match="off the map or on an obstacle"):
        service.loop.plan((0.5, 0.5), (26.5, 10.5))


@pytest.mark.parametrize(
    ("follower", "avoids"),
    [("shortest", False), ("costmap", False), ("replan", True), ("replan_learned", True)],
)
def test_the_follower_decides_what_a_robot_avoids(
    tmp_path: Path, follower: str, avoids: bool
) -> None:
    write_site(tmp_path, forecaster=False)
    svc = LiveService(site_config(f"serve.follower={follower}", forecaster=False), tmp_path)
    start, goal = (3.5, 10.5), (26.5, 10.5)
    feed(svc, 0, [])
    empty = svc.loop.plan(start, goal)
    for t in range(1, 4):
        feed(svc, t, [(x + 0.5, 10.5) for x in range(8, 22, 2)])
    busy = svc.loop.plan(start, goal)
    assert (busy.length_m > empty.length_m + 1.0) == avoids, (busy.length_m, empty.length_m)
    assert (busy.expected_exposure == 0) == avoids  # straight through the row: exposed
    if follower == "shortest":  # every free cell costs 1: the field is the distance
        _, field = svc.loop.robot_fields([(start, goal)])[0]
        g = svc.site.layout.grid
        assert float(sample(field, g, np.array(start[0]), np.array(start[1]))) == pytest.approx(
            23.0, abs=0.3
        )


def test_replanners_price_the_present_or_the_forecast_by_arrival(service: LiveService) -> None:
    for t in range(4):
        feed(service, t, [(10.5, 10.5), (20.5, 5.5)])
    loop, e = service.loop, service.loop.expected
    assert e is not None and e.horizons.size == 10
    base = service.site.layout.cost
    learned = loop.robot_cost(3.5, 10.5)  # the default follower, (e)
    loop.follower = "replan"
    assert np.array_equal(loop.robot_cost(3.5, 10.5), base + e.costs[0])
    far = np.hypot(*(np.array(service.site.layout.grid.cell_centers()) - [[[3.5]], [[10.5]]]))
    at_horizon = far >= 10  # reached after the last horizon: priced by its forecast
    assert np.allclose(learned[at_horizon], (base + e.costs[-1])[at_horizon], equal_nan=True)
    assert not np.allclose(learned, base + e.costs[0], equal_nan=True)


def test_a_robot_is_dispatched_and_commanded_through_its_task(tmp_path: Path) -> None:
    # without a forecaster: the toy CNN's untrained beliefs are noise a robot cannot plan on
    write_site(tmp_path, forecaster=False)
    service = LiveService(site_config(forecaster=False), tmp_path)
    service.fleet.add_tasks([Task("T1", 0.0, "W", "E", 0, 600.0)])
    with pytest.raises(ValueError, match="already known"):
        service.fleet.add_tasks([Task("T1", 0.0, "W", "E", 0, 600.0)])
    with pytest.raises(InputError, match="not a working station"):
        service.fleet.add_tasks([Task("T2", 0.0, "W", "nowhere", 0, 600.0)])
    legs = []
    for t in range(100):
        feed(service, t, [(15.5, 15.5)])
        for rid, c in service.fleet.commands.items():
            if c.heading_deg is not None:
                r = service.fleet.robots[rid]
                assert math.hypot(c.waypoint[0] - r.x, c.waypoint[1] - r.y) <= 1.0 + 1e-9
                service.fleet.pose(rid, t + 1.0, *c.waypoint, None)
        legs.append(service.fleet.robots["amr2"].leg)  # the robot nearer W
        if service.fleet.done:
            break
    assert service.fleet.done == ["T1"], legs[-5:]
    assert legs.index("to_destination") > legs.index("to_origin") == 0
    assert service.fleet.robots["amr1"].leg == "idle" and legs[-1] == "idle"
    assert service.fleet.robots["amr2"].x == pytest.approx(27.5, abs=0.5)
    with pytest.raises(ValueError, match="off the map"):
        service.fleet.pose("amr1", 200.0, -5.0, 3.0, None)


def test_repairing_robots_fields_drives_them_as_recomputing_does(tmp_path: Path) -> None:
    """Two sites, one recomputing each robot's field every second and one repairing it, fed
    the same moving people: the same commands every second."""
    services = []
    for mode in ("recompute", "repair"):
        write_site(tmp_path / mode, forecaster=False)
        svc = LiveService(site_config(f"serve.replan={mode}", forecaster=False), tmp_path / mode)
        svc.fleet.add_tasks([Task("T1", 0.0, "W", "E", 0, 600.0)])
        services.append(svc)
    for t in range(60):
        people = [(5.5 + (t % 20), 10.5), (15.5, 3.5 + (t % 12))]
        commands = []
        for svc in services:
            feed(svc, t, people)
            commands.append(svc.fleet.commands)
            for rid, c in svc.fleet.commands.items():
                if c.heading_deg is not None:
                    svc.fleet.pose(rid, t + 1.0, *c.waypoint, None)
        assert commands[0] == commands[1], t
    assert services[1].loop.replanner.mode == "repair"
    assert services[0].fleet.done == services[1].fleet.done == ["T1"]


def test_bad_messages_are_refused_with_their_reason(service: LiveService) -> None:
    cam = service.site.cameras[0].name
    cases = [
        (("nowhere", [], 1.0), 404, "unknown camera"),
        ((cam, [(0.0, math.nan, 1.0, -1, 1.0)], None), 422, "NaN"),
        ((cam, [(0.0, 99.0, 1.0, -1, 1.0)], None), 422, "off the map"),
        ((cam, [], None), 422, "needs 'until'"),
        ((cam, [(0.0, 2.0, 2.0, -1, 1.0)] * 5001, None), 413, "at most 5000"),
    ]
    for args, status, reason in cases:
        with pytest.raises(Rejected, match=reason) as err:
            service.check(*args)
        assert err.value.status == status
    feed(service, 0, [])
    feed(service, 1, [])
    with pytest.raises(Rejected, match="already closed") as err:
        service.check(cam, [(0.5, 2.0, 2.0, -1, 1.0)], None)
    assert err.value.status == 409
    with pytest.raises(Rejected, match="past the open second"):
        service.check(cam, [(40.0, 2.0, 2.0, -1, 1.0)], None)


def test_a_burst_over_the_queue_drops_the_oldest(tmp_path: Path) -> None:
    write_site(tmp_path)
    svc = LiveService(site_config("serve.limits.queue_max=3"), tmp_path)
    cam = svc.site.cameras[0].name
    for t in range(10):  # the worker is not started: nothing is taken off the queue
        svc.submit(svc.check(cam, [], t + 1.0))
    assert svc.counts["dropped_batches"] == 7 and svc.status()["queue"] == 3
    svc.start()
    deadline = time.monotonic() + 120
    while not svc.idle() and time.monotonic() < deadline:
        time.sleep(0.01)
    svc.stop()
    assert svc.idle() and svc.status()["queue"] == 0


def test_a_follower_that_reads_the_future_cannot_serve() -> None:
    with pytest.raises(ConfigError, match="serve: follower .replan_oracle. cannot run live"):
        site_config("serve.follower=replan_oracle")
