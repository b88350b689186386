"""DVC stage `forecaster`: params.yaml -> heatfleet.tasks.forecaster -> outs (see dvc.yaml)."""

from heatfleet.tasks.runner import main

if __name__ == "__main__":
    main("forecaster")
