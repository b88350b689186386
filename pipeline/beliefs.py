"""DVC stage `beliefs`: params.yaml -> heatfleet.tasks.beliefs -> outs (see dvc.yaml)."""

from heatfleet.tasks.runner import main

if __name__ == "__main__":
    main("beliefs")
