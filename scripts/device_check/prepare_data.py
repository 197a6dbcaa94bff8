"""The data half of prepare.sh: the pickled default body and the reference dataset (CPU path)."""

from __future__ import annotations

import pickle
import shutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from gpu_check import reference_config

from simxr_data.body import load_body
from simxr_data.render import render_dataset
from simxr_data.render.platform import configure_platform


def main(prepared: Path) -> None:
    if configure_platform() != "osmesa":
        raise SystemExit("render the reference with OSMesa (the CPU path): unset PYOPENGL_PLATFORM")
    with open(prepared / "body.pkl", "wb") as f:
        pickle.dump(load_body("anny"), f, protocol=pickle.HIGHEST_PROTOCOL)
    shutil.rmtree(prepared / "reference", ignore_errors=True)
    render_dataset(reference_config(prepared / "reference"))
    print(f"body and reference dataset in {prepared}")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
