"""DVC stage `costmaps`: params.yaml -> heatfleet.tasks.costmaps -> outs (see dvc.yaml)."""

from heatfleet.tasks.runner import main

if __name__ == "__main__":
    main("costmaps")
