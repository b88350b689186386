"""DVC stage `report`: params.yaml -> heatfleet.tasks.report -> outs (see dvc.yaml)."""

from heatfleet.tasks.runner import main

if __name__ == "__main__":
    main("report")
