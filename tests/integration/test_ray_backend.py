"""The simulate stage's Ray backend (a local Ray runtime) gives the same bytes as loky."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
from joblib import Parallel, delayed

from heatfleet.sim.params import SimParams
from heatfleet.tasks.simulate import run_one
from tests.conftest import REPO

pytestmark = pytest.mark.integration
ray = pytest.importorskip("ray")


def _digests(root: Path) -> dict[str, str]:
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*.parquet"))
    }


def test_ray_and_loky_give_the_same_runs(external: Path, tmp_path: Path) -> None:
    import shutil

    import yaml

    from heatfleet.config import compose
    from heatfleet.sim.profiles import parse_profiles

    # the STAR factory's folder as sim_configs writes it: objects.xml + grid.json
    layout_dir = tmp_path / "layouts" / "star_factory"
    layout_dir.mkdir(parents=True)
    shutil.copyfile(
        REPO / "data/external/layouts/seed_factory_objects.xml", layout_dir / "objects.xml"
    )
    (layout_dir / "grid.json").write_text(
        '{"x0": -50.0, "y0": -50.0, "cell": 1.0, "nx": 100, "ny": 100}'
    )
    profiles = tmp_path / "profiles.yaml"
    profiles.write_text(
        yaml.safe_dump(parse_profiles(compose([], REPO)["workers"]).model_dump(mode="json"))
    )
    jobs = [(str(layout_dir), str(profiles), n, 0, 90, None, SimParams(), True) for n in (15, 25)]
    outputs = {}
    for backend in ("loky", "ray"):
        out = tmp_path / backend
        if backend == "ray":
            from ray.util.joblib import register_ray

            ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
            register_ray()
        try:
            Parallel(n_jobs=2, backend=backend)(
                delayed(run_one)(
                    *job[:5], str(out / "star_factory" / f"n{job[2]:03d}_s00"), *job[6:]
                )
                for job in jobs
            )
        finally:
            if backend == "ray":
                ray.shutdown()
        outputs[backend] = _digests(out)
    # two runs of heatmaps, temporary objects, usage and trajectories each
    assert outputs["loky"] == outputs["ray"] and len(outputs["loky"]) == 8
