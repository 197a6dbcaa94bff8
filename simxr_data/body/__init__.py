"""Body models posed by SMPL-24 motion: Anny by default, SMPL through ``smplx`` on request.

* :func:`load_body` - a :class:`RiggedBody` by name and shape;
* :func:`pose_body` - retarget a clip and pose the mesh (batched skinning);
* :class:`RiggedBody`, :class:`PosedBody` - plain data (see :mod:`.model`).
"""

from __future__ import annotations

from pathlib import Path

from .anny_body import DEFAULT_PHENOTYPES, PHENOTYPE_RANGES, anny_body, sample_phenotypes
from .model import RiggedBody, SurfaceCoords
from .posing import PosedBody, pose_body, retarget_clip
from .skinning import Skinner
from .smpl_body import smpl_body

BODY_MODELS: tuple[str, ...] = ("anny", "smpl", "smplx")


def load_body(
    kind: str = "anny", shape: dict[str, float] | None = None, model_path: str | Path | None = None
) -> RiggedBody:
    """The body ``kind`` ("anny", or "smpl"/"smplx" with ``model_path``) at ``shape``.

    Anny's shape is a dict of phenotypes; SMPL's is {"beta0": ..., ...}.
    """
    if kind == "anny":
        return anny_body(shape)
    if kind in ("smpl", "smplx"):
        return smpl_body(kind, model_path, shape)
    raise ValueError(f"unknown body model {kind!r}; choose from {', '.join(BODY_MODELS)}")


__all__ = [
    "BODY_MODELS",
    "DEFAULT_PHENOTYPES",
    "PHENOTYPE_RANGES",
    "PosedBody",
    "RiggedBody",
    "Skinner",
    "SurfaceCoords",
    "anny_body",
    "load_body",
    "pose_body",
    "retarget_clip",
    "sample_phenotypes",
]
