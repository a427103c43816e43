"""``python -m api.plan``: one solver process's warm-up (``api.plan.worker.warm_up``), as the
Docker image's build runs it: the numba loops (``planner.jit``) are compiled into the image's
cache (``NUMBA_CACHE_DIR``) once there, and every container's solver processes load them at
their start instead of compiling them (some 20 s of both cores at a container's first start).
``SPM_WARM_UP_COLLOCATION=0`` leaves the collocation NLPs out, as a solver process would."""

from api.plan.worker import warm_up
from api.settings import Settings

__all__: list[str] = []

warm_up(collocation=Settings.from_env().warm_up_collocation)
