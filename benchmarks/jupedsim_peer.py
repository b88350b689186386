"""The peer of ``benchmarks/simulate.py``: the STAR factory in JuPedSim (dev-only peer).

Same walkable geometry (the world box minus every obstacle box), 100 agents of STAR's
Engineer1–4 (radius 0.3 m, 1.3 m/s) entering at the gate, each profile's cycle as a journey
of queue stages at the stations' access points (a cycle: the last station leads back to the
first), each station releasing one worker per work time (30 s, or 10 s for types 3 and 6): the
journeys and waiting of heatfleet's workers, on JuPedSim's collision-free speed model.
Prints one JSON line: wall time per simulated second at the given ``dt``.
Run: ``python benchmarks/jupedsim_peer.py DT DURATION``.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import jupedsim as jps
import numpy as np
import shapely

from heatfleet.layout.objects_xml import read_objects_xml
from heatfleet.sim.world import build_world

ROOT = Path(__file__).resolve().parents[1]
STAR_XML = ROOT / "data" / "external" / "layouts" / "seed_factory_objects.xml"
CYCLES = {
    "Engineer1": [1, 2, 3],
    "Engineer2": [5, 6, 7, 8],
    "Engineer3": [4, 3, 6, 8],
    "Engineer4": [7, 2, 4, 5, 1],
}


def main(dt: float, duration: float) -> None:
    layout = read_objects_xml(STAR_XML, layout_id="star_factory")
    world = build_world(layout)
    nav = world.nav
    boxes = [shapely.Polygon(o.corners()).buffer(0.0) for o in layout.objects if o.is_obstacle]
    walkable = shapely.box(nav.x0, nav.y0, nav.x1, nav.y1).difference(shapely.unary_union(boxes))
    if walkable.geom_type == "MultiPolygon":
        walkable = max(walkable.geoms, key=lambda g: g.area)
    sim = jps.Simulation(model=jps.CollisionFreeSpeedModel(), geometry=walkable, dt=dt)
    stage_of: dict[int, int] = {}
    release: dict[int, float] = {}
    for t in range(1, 9):  # one station per type: the first of the type
        k = world.of_type(t)[0]
        tgt = world.targets[k]
        spots = [tgt.access, *tgt.slots]
        spots = [p for p in spots if walkable.contains(shapely.Point(p).buffer(0.3))] or [
            tgt.access
        ]
        stage_of[t] = sim.add_queue_stage(spots)
        release[stage_of[t]] = 10.0 if t in (3, 6) else 30.0
    journeys = {}
    for name, cycle in CYCLES.items():
        stages = [stage_of[t] for t in cycle]
        journey = jps.JourneyDescription(stages)
        for a, b in zip(stages, stages[1:] + stages[:1], strict=True):
            journey.set_transition_for_stage(a, jps.Transition.create_fixed_transition(b))
        journeys[name] = (sim.add_journey(journey), stages[0])
    g = world.gate
    rng = np.random.default_rng(0)
    names = list(CYCLES)
    spawned, last_release = 0, dict.fromkeys(release, 0.0)
    start = time.perf_counter()
    steps = int(duration / dt)
    for step in range(steps):
        now = step * dt
        if spawned < 100 and now >= spawned * 2.0:  # the arrival window of 200 s
            x = g.pos[0] + rng.uniform(-g.scale[0] / 2 + 0.4, g.scale[0] / 2 - 0.4)
            journey_id, stage_id = journeys[names[spawned % 4]]
            try:
                sim.add_agent(
                    jps.CollisionFreeSpeedModelAgentParameters(
                        position=(float(x), float(g.pos[1])),
                        journey_id=journey_id,
                        stage_id=stage_id,
                        radius=0.3,
                        desired_speed=1.3,
                    )
                )
                spawned += 1
            except Exception:  # the spawn point is taken (JuPedSim refuses overlaps): next step
                pass
        for sid, every in release.items():
            if now - last_release[sid] >= every:
                stage = sim.get_stage(sid)
                if stage.count_enqueued() > 0:
                    stage.pop(1)
                last_release[sid] = now
        sim.iterate()
    wall = time.perf_counter() - start
    print(
        json.dumps(
            {
                "dt": dt,
                "simulated_s": duration,
                "wall_s": wall,
                "agents": sim.agent_count(),
                "wall_s_per_simulated_hour": wall / duration * 3600,
            }
        )
    )


if __name__ == "__main__":
    main(float(sys.argv[1]), float(sys.argv[2]))
