"""The SPM's model: its parameters, rotations, kinematics, dynamics (numeric and symbolic),
workspace and sensing, all in SI units on arrays of poses (N, 2)."""

__all__: list[str] = []
