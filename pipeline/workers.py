"""DVC stage `workers`: params.yaml -> heatfleet.tasks.workers -> outs (see dvc.yaml)."""

from heatfleet.tasks.runner import main

if __name__ == "__main__":
    main("workers")
