"""A pose-pretrained image encoder: the students' backbone, trained once to regress the
headset-frame joints from the images, then frozen.

:mod:`.config` (``EncoderConfig``), :mod:`.model` (``PoseEncoderNet``: the students'
siamese backbone and a linear joint head), :mod:`.file` (its checkpoint: read back with
``torch.load(weights_only=True)``, identified by the file's SHA-256). Training:
:mod:`simxr_bench.train.encoder`; the latent cache of the frozen path:
:mod:`simxr_bench.train.latents`.
"""

from .config import EncoderConfig
from .file import PretrainedEncoder, load_encoder
from .model import PoseEncoderNet

__all__ = ["EncoderConfig", "PoseEncoderNet", "PretrainedEncoder", "load_encoder"]
