"""DVC stage `simulate`: params.yaml -> heatfleet.tasks.simulate -> outs (see dvc.yaml)."""

from heatfleet.tasks.runner import main

if __name__ == "__main__":
    main("simulate")
