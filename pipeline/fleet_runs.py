"""DVC stage `fleet_runs`: params.yaml -> heatfleet.tasks.fleet_runs -> outs (see dvc.yaml)."""

from heatfleet.tasks.runner import main

if __name__ == "__main__":
    main("fleet_runs")
