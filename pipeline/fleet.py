"""DVC stage `fleet`: params.yaml -> heatfleet.tasks.fleet -> outs (see dvc.yaml)."""

from heatfleet.tasks.runner import main

if __name__ == "__main__":
    main("fleet")
