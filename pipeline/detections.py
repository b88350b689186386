"""DVC stage `detections`: params.yaml -> heatfleet.tasks.detections -> outs (see dvc.yaml)."""

from heatfleet.tasks.runner import main

if __name__ == "__main__":
    main("detections")
