"""DVC stage `seed_layout`: params.yaml -> heatfleet.tasks.seed_layout -> outs (see dvc.yaml)."""

from heatfleet.tasks.runner import main

if __name__ == "__main__":
    main("seed_layout")
