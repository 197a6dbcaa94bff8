from .dataset import Dataset  # noqa: F401  (simxr_data.Dataset)
