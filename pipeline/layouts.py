"""DVC stage `layouts`: params.yaml -> heatfleet.tasks.layouts -> outs (see dvc.yaml)."""

from heatfleet.tasks.runner import main

if __name__ == "__main__":
    main("layouts")
