"""Derive the Aria SLAM cameras' radial vignetting profile shipped as
``camera_rigs/aria_slam_vignetting.json`` from the measured vignetting image.

Source: ``slam_vignetting_full_reso_mask.png`` of projectaria_tools
(https://github.com/facebookresearch/projectaria_tools, ``data/gen1/vignetting_mask/``,
Apache-2.0; the mask projectaria's ``DeviceCalibration.load_devignetting_mask`` loads): the
measured vignetting of Aria Gen1's SLAM cameras at their full 640x480 resolution, 8 bits,
255 = no fall-off. Pixels outside a circle of radius 330 px about the image centre are 0:
not measured (it is the cameras' valid radius; the renderer masks them anyway).

Derivation (every step below, in :func:`derive`):

1. gain = value / 255 over the measured pixels (value > 0);
2. the centre of the vignetting: least-squares fit of gain = polynomial in r^2 (degree 4)
   with the centre free, r the distance from it; the profile is the fall-off about this
   centre, and a rig applies it about each camera's principal point (the shipped rig's two
   SLAM cameras have theirs within 5 px of the fitted centre);
3. normalised radius rho = r / (half the image diagonal) = r / 400 px;
4. 64 samples, rho = 0 .. 0.8 (r up to 320 px, where every ring around the centre still lies
   inside the measured circle): the gain at each is the mean of the measured pixels within
   half a sample spacing (2.5 px) of that radius; clipped to [0, 1];
5. how radial the measurement is: the RMS and largest difference between the image and the
   profile about the fitted centre, printed and stored with the profile.

    python scripts/derive_aria_vignetting.py PATH/TO/slam_vignetting_full_reso_mask.png [--check]

writes the profile (or, with ``--check``, compares it with the shipped one and exits 1 if it
differs by more than 1e-5).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np
from scipy.optimize import least_squares

SAMPLES = 64
RHO_MAX = 0.8
FIT_DEGREE = 4  # polynomial in r^2 for the centre fit
OUT = Path(__file__).resolve().parents[1] / "camera_rigs" / "aria_slam_vignetting.json"
SOURCE = (
    "Measured vignetting of the Aria Gen1 SLAM cameras (640x480): slam_vignetting_full_reso_mask.png of "
    "projectaria_tools (https://github.com/facebookresearch/projectaria_tools, data/gen1/vignetting_mask/, "
    "Apache-2.0), the Project Aria sample data that DeviceCalibration.load_devignetting_mask reads. "
    "Reduced to this radial profile by scripts/derive_aria_vignetting.py."
)


def derive(png: Path) -> dict:
    """The profile (as written to the JSON file) from the measured vignetting image."""
    image = cv2.imread(str(png), cv2.IMREAD_UNCHANGED)
    if image is None or image.ndim != 2 or image.dtype != np.uint8:
        raise SystemExit(f"{png}: expected an 8-bit single-channel PNG")
    h, w = image.shape
    v, u = np.nonzero(image)  # measured pixels (pixel centres at integer coordinates)
    gain = image[v, u].astype(np.float64) / 255.0
    half_diagonal = 0.5 * float(np.hypot(w, h))

    def residual(p: np.ndarray) -> np.ndarray:
        r2 = ((u - p[0]) ** 2 + (v - p[1]) ** 2) / half_diagonal**2
        return np.polyval(p[:1:-1], r2) - gain

    start = np.array([(w - 1) / 2, (h - 1) / 2, 1.0] + [0.0] * FIT_DEGREE)
    centre = least_squares(residual, start).x[:2]
    rho = np.hypot(u - centre[0], v - centre[1]) / half_diagonal
    radius = np.linspace(0.0, RHO_MAX, SAMPLES)
    half_step = 0.5 * (radius[1] - radius[0])
    profile = np.array([gain[np.abs(rho - r) <= half_step].mean() for r in radius]).clip(0.0, 1.0)
    inside = rho <= RHO_MAX
    diff = np.interp(rho[inside], radius, profile) - gain[inside]
    return {
        "schema": "simxr-vignetting/1",
        "description": (
            "Aria Gen1 SLAM cameras: gain against rho = distance from the principal point / half the image "
            "diagonal; linear between samples, the last value beyond."
        ),
        "source": SOURCE,
        "derivation": (
            f"mean of the measured pixels (value > 0) in rings of {2 * half_step * half_diagonal:.2f} px about "
            f"the fitted vignetting centre ({centre[0]:.2f}, {centre[1]:.2f}) px of the {w}x{h} image; image "
            f"minus profile inside rho {RHO_MAX}: RMS {np.sqrt(np.mean(diff**2)):.4f}, largest "
            f"{np.abs(diff).max():.4f} (the image's own asymmetry)"
        ),
        "radius": [round(float(r), 6) for r in radius],
        "gain": [round(float(g), 5) for g in profile],
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("png", type=Path, help="slam_vignetting_full_reso_mask.png")
    parser.add_argument("--check", action="store_true", help="compare with the shipped profile instead of writing")
    args = parser.parse_args()
    profile = derive(args.png)
    print(profile["derivation"])
    if args.check:
        shipped = json.loads(OUT.read_text())
        worst = float(np.max(np.abs(np.subtract(shipped["gain"], profile["gain"]))))
        print(f"largest difference from {OUT.name}: {worst:.2g}")
        return 0 if worst <= 1e-5 and shipped["radius"] == profile["radius"] else 1
    OUT.write_text(json.dumps(profile, indent=1) + "\n")
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
