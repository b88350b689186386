"""DVC stage `average`: params.yaml -> heatfleet.tasks.average -> outs (see dvc.yaml)."""

from heatfleet.tasks.runner import main

if __name__ == "__main__":
    main("average")
