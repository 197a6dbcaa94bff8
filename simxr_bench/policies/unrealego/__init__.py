"""UnrealEgo (Akada et al., ECCV 2022), the paper's kinematic baseline: 2D heatmaps per view,
lifted to 3D joints in the headset frame by an autoencoder; no simulation.

:mod:`.config` (the network's dataclass), :mod:`.heatmaps` (stage 1's targets),
:mod:`.model` (both stages), :mod:`.data` (a dataset's frames as training samples).
Training: :mod:`simxr_bench.train.unrealego`; evaluation: :mod:`simxr_bench.eval.unrealego`.
"""

from .config import UnrealEgoConfig
from .model import HeatmapNet, PoseAutoEncoder, UnrealEgoNet

__all__ = ["HeatmapNet", "PoseAutoEncoder", "UnrealEgoConfig", "UnrealEgoNet"]
