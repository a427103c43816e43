"""The HTTP service of spm-planner: ``api.main:app`` is its ASGI app (see api.main)."""
