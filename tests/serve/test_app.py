"""The HTTP API on a real loopback server: every endpoint, the bearer token, bad messages
answered with a 4xx and counted while the service keeps running, the live page served."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator

import numpy as np
import pytest

from heatfleet.planning.fields import distance_field
from heatfleet.planning.goals import point_goal
from heatfleet.serve.app import create_app
from heatfleet.serve.replay import Client
from heatfleet.serve.service import LiveService
from tests.serve.conftest import TOKEN, site_config, write_site
from tests.serve.server import running


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[LiveService, str]]:
    root = tmp_path_factory.mktemp("site")
    write_site(root)
    svc = LiveService(
        site_config("serve.limits.batch_max=50", "serve.limits.body_max_bytes=20000"), root
    )
    svc.start()
    with running(create_app(svc, TOKEN)) as url:
        yield svc, url
    svc.stop()


def settle(svc: LiveService, frames: int, timeout_s: float = 300.0) -> None:
    deadline = time.monotonic() + timeout_s
    while (svc.counts["frames"] < frames or not svc.idle()) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert svc.counts["frames"] >= frames


def second(client: Client, svc: LiveService, t: int, people: list[tuple[float, float]]) -> None:
    for cam in svc.site.cameras:
        dets = [{"t": float(t), "x": x, "y": y, "track_id": k} for k, (x, y) in enumerate(people)]
        status, body = client.call(
            "POST", "/v1/detections", {"camera": cam.name, "until": t + 1.0, "detections": dets}
        )
        assert status == 202, body


def test_the_loop_through_http(served: tuple[LiveService, str]) -> None:
    svc, url = served
    client = Client(url, TOKEN)
    assert client.call("GET", "/v1/health") == (200, {"status": "ok"})
    status, site = client.call("GET", "/v1/site")
    assert status == 200 and site["grid"]["nx"] == 30 and len(site["cameras"]) == 2
    assert client.call("GET", "/v1/frame")[0] == 404  # no frame yet
    status, body = client.call(
        "POST",
        "/v1/tasks",
        [{"task_id": "T1", "origin": "W", "destination": "E", "priority": 0, "due_s": 900}],
    )
    assert status == 201 and body["pending"] == 1
    for t in range(4):
        second(client, svc, t, [(14.5, 10.5)])  # in both cameras' overlap: one person
    settle(svc, 4)
    status, frame = client.call("GET", "/v1/frame")
    assert status == 200 and frame["t"] == 3 and len(frame["people"]) == 1
    assert frame["unobserved"] == [] and sum(frame["counts"]["values"]) >= 1
    status, fc = client.call("GET", "/v1/forecast?horizon=2")
    assert status == 200 and fc["horizon"] == 2
    status, cost = client.call("GET", "/v1/costmap")
    assert status == 200 and len(cost["cost"]) == 600 and cost["cost"][0] is None  # a wall
    status, field = client.call("GET", "/v1/fields/station1")
    assert status == 200 and field["shape"] == [21, 31]
    status, to_point = client.call("GET", "/v1/fields?x=26.5&y=5.5")
    values = np.array([np.inf if v is None else v for v in to_point["values"]]).reshape(21, 31)
    with svc.lock:
        cost, grid = svc.loop.cost, svc.site.layout.grid
    want = distance_field(cost, point_goal(grid, cost, 26.5, 5.5), grid.cell)
    assert status == 200 and np.allclose(values, want, atol=1e-3)  # inf where inf
    assert values[5, 3] > values[5, 20] > values[5, 26]  # downhill to the goal
    status, plan = client.call("POST", "/v1/plan", {"start": [3.5, 5.5], "goal": [26.5, 5.5]})
    assert status == 200 and plan["length_m"] >= 23 and plan["waypoints"][-1] == [26.5, 5.5]
    status, robots = client.call("GET", "/v1/robots")
    legs = {r["robot_id"]: r["leg"] for r in robots["robots"]}
    assert status == 200 and sorted(legs.values()) == ["idle", "to_origin"]
    busy = next(r for r, leg in legs.items() if leg == "to_origin")
    status, cmd = client.call("GET", f"/v1/robots/{busy}/command")
    assert status == 200 and cmd["task_id"] == "T1" and cmd["goal"] == [2.5, 10.5]
    status, answer = client.call("POST", f"/v1/robots/{busy}/pose", {"t": 4.0, "x": 13.0, "y": 4.5})
    assert status == 200 and answer["command"]["robot_id"] == busy
    status, live = client.call("GET", "/v1/live?horizon=3")
    assert status == 200 and live["frame"]["t"] == 3 and live["forecast"]["horizon"] == 3
    assert len(live["robots"]["robots"]) == 2 and live["status"]["counts"]["frames"] >= 4
    status, doc = client.call("GET", "/openapi.json")
    assert status == 200 and "/v1/detections" in doc["paths"]


def test_bad_messages_get_a_4xx_with_the_reason_and_are_counted(
    served: tuple[LiveService, str],
) -> None:
    svc, url = served
    client = Client(url, TOKEN)
    cam = svc.site.cameras[0].name
    if svc.loop.t is None:  # alone on its worker: close seconds 0-3 first
        for t in range(4):
            second(client, svc, t, [])
        settle(svc, 4)
    ok = {"camera": cam, "detections": [{"t": 1e6, "x": 2.0, "y": 2.0}]}
    cases = [
        (Client(url, None), "/v1/detections", ok, 401, "bearer token"),
        (Client(url, "wrong"), "/v1/detections", ok, 401, "bearer token"),
        (
            client,
            "/v1/detections",
            {"camera": "nope", "until": 1.0, "detections": []},
            404,
            "unknown camera",
        ),
        (
            client,
            "/v1/detections",
            {"camera": cam, "detections": [{"t": 1.0, "x": 99.0, "y": 2.0}]},
            422,
            "off the map",
        ),
        (
            client,
            "/v1/detections",
            {"camera": cam, "detections": [{"t": 0.0, "x": 2.0, "y": 2.0}]},
            409,
            "already closed",
        ),
        (client, "/v1/detections", ok, 422, "past the open second"),
        (
            client,
            "/v1/detections",
            {"camera": cam, "detections": [{"t": 9.0, "x": 2.0}]},
            422,
            "detections.0.y",
        ),
        (
            client,
            "/v1/detections",
            {"camera": cam, "detections": [{"t": 9.0, "x": 2.0, "y": 2.0}] * 51},
            413,
            "at most 50",
        ),
        (
            client,
            "/v1/detections",
            {"camera": cam, "detections": [{"t": 9.0, "x": 2.0, "y": 2.0}] * 800},
            413,
            "body over",
        ),
        (client, "/v1/robots/amr9/pose", {"t": 1.0, "x": 2.0, "y": 2.0}, 404, "unknown robot"),
        (client, "/v1/robots/amr1/pose", {"t": 1.0, "x": 0.5, "y": 0.5}, 422, "off the map"),
        (
            client,
            "/v1/tasks",
            [{"task_id": "T9", "origin": "W", "destination": "X", "due_s": 9}],
            422,
            "not a working station",
        ),
        (client, "/v1/plan", {"start": [0.5, 0.5], "goal": [5.5, 5.5]}, 422, "on an obstacle"),
    ]
    before = sum(v for k, v in svc.status()["counts"].items() if k.startswith("rejected_"))
    for who, path, body, status, reason in cases:
        got, answer = who.call("POST", path, body)
        assert got == status and reason in json.dumps(answer), (path, got, answer)
    raw = Client(url, TOKEN)
    raw._conn.request(
        "POST",
        "/v1/detections",
        b'{"camera": "x", "detections": [{"t": NaN',
        {"Content-Type": "application/json", "Authorization": f"Bearer {TOKEN}"},
    )
    r = raw._conn.getresponse()
    assert r.status == 422 and r.read()
    # streamed in chunks, without a Content-Length: the limit holds all the same
    plan = json.dumps({"start": [3.5, 5.5], "goal": [26.5, 5.5]}).encode()
    for chunks, status in (([plan[:9], plan[9:]], 200), ([b" " * 8000] * 3 + [plan], 413)):
        raw._conn.request(
            "POST",
            "/v1/plan",
            iter(chunks),
            {"Content-Type": "application/json", "Transfer-Encoding": "chunked"},
            encode_chunked=True,
        )
        r = raw._conn.getresponse()
        assert r.status == status and r.read(), r.status
    assert client.call("GET", "/v1/fields?x=99&y=2")[0] == 422  # a goal off the map
    counts = svc.status()["counts"]
    after = sum(v for k, v in counts.items() if k.startswith("rejected_"))
    assert after - before == len(cases) + 3 and counts["rejected_auth"] >= 2
    assert client.call("GET", "/v1/health") == (200, {"status": "ok"})  # still serving


def test_the_live_page_is_served(served: tuple[LiveService, str]) -> None:
    _, url = served
    import urllib.request

    with urllib.request.urlopen(f"{url}/") as r:
        html = r.read().decode()
    assert r.status == 200 and "<canvas" in html and "/v1/live" in html
