"""Hydra app for multirun sweeps over any stage's task function.

Run ``python -m heatfleet.sweep -m stage=detections heatmap.human_radius_m=0.25,0.3`` from the
repository root. Each job composes ``conf/sweep.yaml`` (``config.yaml`` plus the stage and the
launcher), validates it like ``params.yaml``, points ``paths.data``, ``paths.models`` and
``paths.reports`` into its own Hydra output folder (inputs still come from ``paths.external``;
a stage that only reads ``data/`` or ``models/``, as ``forecaster``, ``rl`` and ``fleet`` do
(:data:`heatfleet.tasks.READS_ONLY`), keeps reading the repository's),
runs the task under an MLflow run and returns the metrics. The launcher is joblib locally;
``hydra/launcher=submitit_slurm`` or ``hydra/launcher=ray`` (the ``cluster`` extra) on clusters.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, cast

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from heatfleet.config import conf_dir, repo_root
from heatfleet.tasks import READS_ONLY, STAGES
from heatfleet.tasks.runner import execute

CONF_DIR = str(conf_dir())
"""The ``conf/`` Hydra composes: the checkout's, else the packaged copy, so that the app loads
(and ``--help`` works) anywhere; a job itself needs a checkout (:func:`main`)."""


def job_params(cfg: DictConfig, output_dir: str | Path, root: Path) -> tuple[str, dict[str, Any]]:
    """The stage and the validated-to-be params of one sweep job, outputs redirected."""
    container = OmegaConf.to_container(cfg, resolve=True)
    assert isinstance(container, dict)
    data = cast(dict[str, Any], container)  # a composed config's keys are strings
    stage = str(data.pop("stage"))
    if stage not in STAGES:
        raise SystemExit(f"error: stage must be one of {', '.join(STAGES)}, got {stage!r}")
    out = Path(output_dir).resolve()
    paths = data["paths"]
    paths["external"] = str((root / paths["external"]).resolve())
    for key in ("data", "models", "reports"):
        if key in READS_ONLY.get(stage, ()):
            paths[key] = str((root / paths[key]).resolve())
        else:
            paths[key] = str(out / key)
    return stage, data


@hydra.main(config_path=CONF_DIR, config_name="sweep", version_base="1.3")
def main(cfg: DictConfig) -> dict[str, Any]:
    """Run one sweep job; Hydra calls this once per point of the sweep.

    Raises:
        SystemExit: outside a heatfleet checkout: a job reads ``paths.external`` (and, for the
            stages of :data:`~heatfleet.tasks.READS_ONLY`, ``data/`` and ``models/``) from the
            repository and, by default, tracks into its ``mlflow.db``.
    """
    try:
        root = repo_root()
    except ValueError as exc:  # repo_root's ConfigError: no conf/config.yaml here or above
        raise SystemExit(f"error: a sweep job runs in a heatfleet checkout: {exc}") from None
    stage, params = job_params(cfg, HydraConfig.get().runtime.output_dir, root)
    return execute(stage, params, root)


if __name__ == "__main__":
    main()
