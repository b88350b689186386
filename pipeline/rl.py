"""DVC stage `rl`: params.yaml -> heatfleet.tasks.rl -> outs (see dvc.yaml)."""

from heatfleet.tasks.runner import main

if __name__ == "__main__":
    main("rl")
