"""simxr_bench: the physics-based benchmark (MuJoCo humanoid, teacher imitator, methods, metrics)."""
