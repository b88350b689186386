"""DVC stage `sim_configs`: params.yaml -> heatfleet.tasks.sim_configs -> outs (see dvc.yaml)."""

from heatfleet.tasks.runner import main

if __name__ == "__main__":
    main("sim_configs")
