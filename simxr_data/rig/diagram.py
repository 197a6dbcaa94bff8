"""Human-readable views of a rig: a text summary and a PNG of the frusta and FOV coverage.

Everything is drawn in the Head joint frame of the default body at rest
(x forward, y left, z up, metres); directions on the coverage map are seen from
the headset origin, azimuth positive to the wearer's left, elevation up.
Imported lazily by the CLI (matplotlib is slow to import).
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np

from ..atomic import atomic_path
from ..cameras.fov import axis_fov, outline_rays
from ..skeleton import DEFAULT_SKELETON, JOINT_INDEX, JOINT_NAMES, PARENTS
from .model import Rig

FRUSTUM_LENGTH_M = 0.12
HEAD_CENTRE_M = np.array([0.01, 0.0, 0.08])  # head ellipsoid, Head joint frame (approximate)
HEAD_RADII_M = np.array([0.10, 0.08, 0.12])
_MAP_LABELS = ("Pelvis", "L_Wrist", "R_Wrist", "L_Knee", "R_Knee", "L_Ankle", "R_Ankle")


def _rest_joints_in_head() -> np.ndarray:
    rest = DEFAULT_SKELETON.rest_positions()
    return rest - rest[JOINT_INDEX["Head"]]


def _deg(rad: float) -> float:
    return math.degrees(rad)


def _yaw_pitch(axis: np.ndarray) -> tuple[float, float]:
    """Yaw (+ = left) and pitch (+ = up) in degrees of a headset-frame direction."""
    return _deg(math.atan2(axis[0], axis[2])), _deg(math.asin(max(-1.0, min(1.0, axis[1]))))


def coverage_map(rig: Rig, step_deg: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Number of cameras seeing each far-away direction: (azimuth, elevation, count[el, az]).

    Directions are in the Head frame (azimuth atan2(y, x), + left; elevation + up).
    """
    az = np.radians(np.arange(-180.0, 180.0, step_deg) + step_deg / 2)
    el = np.radians(np.arange(-90.0, 90.0, step_deg) + step_deg / 2)
    A, E = np.meshgrid(az, el)
    d_head = np.stack((np.cos(E) * np.cos(A), np.cos(E) * np.sin(A), np.sin(E)), -1)
    count = np.zeros(A.shape, dtype=int)
    for c in rig.cameras:
        R = (rig.T_head_headset @ c.T_headset_camera)[:3, :3]
        count += c.camera.valid(d_head @ R).astype(int)  # R^T d, row-wise
    return np.degrees(az), np.degrees(el), count


def visible_joints(rig: Rig) -> dict[str, list[str]]:
    """Per camera, the joints of the default body at rest that it sees."""
    joints = _rest_joints_in_head()
    out = {}
    for c in rig.cameras:
        T = np.linalg.inv(rig.T_head_camera(c.label))
        p = joints @ T[:3, :3].T + T[:3, 3]
        ok = c.camera.valid(p)
        out[c.label] = [n for n, v in zip(JOINT_NAMES, ok) if v and n != "Head"]
    return out


def rig_summary(rig: Rig) -> str:
    """Cameras, FOV per axis, baselines, axis angles, coverage and visible joints."""
    r = rig.render
    lines = [
        (
            f"rig {rig.name}: {len(rig.cameras)} cameras; render {r.size[0]}x{r.size[1]} -> "
            f"output {r.output_size[0]}x{r.output_size[1]}"
            f"{', monochrome' if r.monochrome else ', colour'}"
        ),
    ]
    if rig.description:
        lines.append(f"  {rig.description}")
    t = rig.T_head_headset[:3, 3]
    lines.append(
        f"  mount: headset origin at ({t[0]:.3f}, {t[1]:.3f}, {t[2]:.3f}) m in the Head frame "
        "(x fwd, y left, z up); headset axes x left, y up, z forward"
    )
    lines.append(
        f"  {'camera':<18} {'model':<10} {'size':>8} {'fx, fy (px)':>16} {'cx, cy (px)':>16} "
        f"{'FOV h x v':>13} {'max ray':>8} {'radius':>7} {'position (m, headset)':>24} "
        f"{'yaw, pitch':>12}"
    )
    for c in rig.cameras:
        m = c.camera
        fh, fv = axis_fov(m)
        yaw, pitch = _yaw_pitch(c.optical_axis)
        p = c.position
        radius = "-" if m.valid_radius is None else f"{m.valid_radius:.0f}"
        lines.append(
            f"  {c.label:<18} {m.name:<10} {m.width:>4}x{m.height:<3} "
            f"{m.focal[0]:>7.2f},{m.focal[1]:>7.2f} "
            f"{m.principal_point[0]:>7.2f},{m.principal_point[1]:>7.2f} "
            f"{_deg(fh):>6.1f} x{_deg(fv):>5.1f} {_deg(m.max_ray_angle):>7.1f}d {radius:>7} "
            f"({p[0]:+.3f}, {p[1]:+.3f}, {p[2]:+.3f}) {yaw:>+6.1f},{pitch:>+5.1f}"
        )
    for a, b in itertools.combinations(rig.cameras, 2):
        base = np.linalg.norm(a.position - b.position)
        ang = _deg(math.acos(np.clip(a.optical_axis @ b.optical_axis, -1, 1)))
        lines.append(f"  {a.label} - {b.label}: baseline {base:.4f} m, optical axes {ang:.1f} deg apart")
    _, el, count = coverage_map(rig)
    w = np.cos(np.radians(el))[:, None] * np.ones_like(count)
    seen = (w * (count > 0)).sum() / w.sum()
    low = el < 0
    seen_low = (w[low] * (count[low] > 0)).sum() / w[low].sum()
    lines.append(
        f"  coverage: {100 * seen:.0f}% of all directions, {100 * seen_low:.0f}% of those below "
        f"the horizon; overlap of 2+ cameras {100 * (w * (count > 1)).sum() / w.sum():.0f}%"
    )
    for label, names in visible_joints(rig).items():
        lines.append(f"  {label} sees at rest (T-pose): {', '.join(names) if names else 'no joint'}")
    return "\n".join(lines)


def _head_surface() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
    x = HEAD_CENTRE_M[0] + HEAD_RADII_M[0] * np.cos(u) * np.sin(v)
    y = HEAD_CENTRE_M[1] + HEAD_RADII_M[1] * np.sin(u) * np.sin(v)
    z = HEAD_CENTRE_M[2] + HEAD_RADII_M[2] * np.cos(v)
    return x, y, z


def draw_rig(rig: Rig, path: str | Path) -> Path:
    """Write a PNG: the frusta on a head (left) and the FOV coverage map (right)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    fig = plt.figure(figsize=(14, 6.2), dpi=100)
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.plot_wireframe(*_head_surface(), color="0.75", linewidth=0.4)
    joints = _rest_joints_in_head()
    for j, p in enumerate(PARENTS):
        if p >= 0 and max(np.linalg.norm(joints[j]), np.linalg.norm(joints[p])) < 0.45:
            ax.plot(*np.stack((joints[p], joints[j]), 1), color="0.3", linewidth=1.5)
    eyes = rig.T_head_headset[:3, 3]
    ax.scatter(*eyes, color="k", marker="x", s=30)
    colours = plt.get_cmap("tab10")
    for i, c in enumerate(rig.cameras):
        T = rig.T_head_camera(c.label)
        rays = outline_rays(c.camera) @ T[:3, :3].T
        centre, tips = T[:3, 3], T[:3, 3] + FRUSTUM_LENGTH_M * rays
        col = colours(i % 10)
        ax.plot(*np.vstack((tips, tips[:1])).T, color=col, linewidth=1.2)
        for k in range(0, len(tips), len(tips) // 8):
            ax.plot(*np.stack((centre, tips[k]), 1), color=col, linewidth=0.8)
        axis_tip = centre + 1.3 * FRUSTUM_LENGTH_M * T[:3, 2]
        ax.plot(*np.stack((centre, axis_tip), 1), color=col, linestyle="--", linewidth=1.0)
        ax.text(*axis_tip, c.label, color=col, fontsize=8)
    lim = 0.3
    ax.set(xlim=(-lim + 0.1, lim + 0.1), ylim=(-lim, lim), zlim=(-lim + 0.05, lim + 0.05))
    ax.set_box_aspect((1, 1, 1))
    ax.set(xlabel="x forward (m)", ylabel="y left (m)", zlabel="z up (m)")
    ax.view_init(elev=18, azim=35)  # from the front left
    ax.set_title(f"{rig.name}: camera frusta on the head (Head joint frame)")

    az, el, count = coverage_map(rig)
    ax2 = fig.add_subplot(1, 2, 2)
    n = len(rig.cameras)
    im = ax2.imshow(
        count,
        origin="lower",
        extent=(az[0], az[-1], el[0], el[-1]),
        aspect="auto",
        cmap=plt.get_cmap("viridis", n + 1),
        vmin=-0.5,
        vmax=n + 0.5,
    )
    fig.colorbar(im, ax=ax2, ticks=range(n + 1), label="cameras seeing the direction")
    d = joints - eyes
    jaz = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
    jel = np.degrees(np.arctan2(d[:, 2], np.linalg.norm(d[:, :2], axis=1)))
    body = [j for j, name in enumerate(JOINT_NAMES) if name != "Head"]
    ax2.scatter(jaz[body], jel[body], color="w", edgecolor="k", s=18, zorder=3)
    for name in _MAP_LABELS:
        j = JOINT_INDEX[name]
        ax2.annotate(name, (jaz[j], jel[j]), color="w", fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax2.set_xlim(180, -180)  # the wearer's left on the left
    ax2.set(xlabel="azimuth (deg, + = left)", ylabel="elevation (deg)")
    ax2.set_title("FOV coverage from the headset; dots: body joints at rest (T-pose)")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    return path
