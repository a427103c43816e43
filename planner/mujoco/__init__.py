"""The SPM in MuJoCo: its MJCF model, the simulation of a plan, and the replay of a plan with
a controller (the ``sim`` extra: ``pip install spm-planner[sim]``)."""

__all__: list[str] = []
