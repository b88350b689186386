"""DVC stage `samples`: params.yaml -> heatfleet.tasks.samples -> outs (see dvc.yaml)."""

from heatfleet.tasks.runner import main

if __name__ == "__main__":
    main("samples")
