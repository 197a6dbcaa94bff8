"""Where the compared images come from, each camera's images at the comparison scale.

The comparison scale is the synthetic dataset's output size (per camera). A rendered
dataset is already there: the renderer area-averages from its render size. Real frames
are area-averaged (``cv2.INTER_AREA``) from their sensor size by an integer factor, as
``adt-shards`` and SimXR's own pipeline shrink them; only the scale has to match, not the
orientation (Aria's raw SLAM images are sideways, ADT shards upright): every statistic is
taken inside each image's own camera model (valid region, principal point), and none
depends on which way the rows run except through that model.

Sources (:func:`real_source`):

* an Aria VRS file, or a folder holding ``video.vrs`` (an ADT sequence): the SLAM
  streams and the file's factory calibration, via projectaria_tools (the ``aria`` extra);
* a dataset folder (``dataset.json``): ADT shards (``simxr-data adt-shards``) or any
  dataset, read with its stored camera models;
* a folder of PNGs (8-bit monochrome): each taken as an image of the dataset camera whose
  label its file name contains (else the dataset's first camera).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..adt.vrs import VRS_NAME, open_slam_vrs
from ..cameras import CameraModel, CameraParameterError, make_camera
from ..dataset import Dataset
from ..errors import InputError
from .stats import ImageGeometry, area_downsample, geometry_of

SOURCE_KINDS = ("render", "adt", "vrs", "png")


@dataclass(frozen=True, eq=False)
class CameraImages:
    """The images [N of h, w] uint8 of one camera at the comparison scale, and where the
    statistics look in them (``geometry``, the camera's own model at that size)."""

    label: str
    geometry: ImageGeometry
    images: tuple[np.ndarray, ...]


@dataclass(frozen=True, eq=False)
class ImageSource:
    """One side of the comparison: ``name`` as given, ``kind`` one of :data:`SOURCE_KINDS`."""

    name: str
    kind: str
    cameras: tuple[CameraImages, ...]

    @property
    def count(self) -> int:
        return sum(len(c.images) for c in self.cameras)


def stored_cameras(ds: Dataset) -> dict[str, CameraModel]:
    """The exact camera models of a dataset's stored images (its first sequence's /sequence
    message), by label."""
    if not ds.sequence_ids:
        raise InputError(ds.root, "the dataset holds no sequence")
    info = ds.info(ds.sequence_ids[0])
    out = {}
    for label in ds.cameras:
        c = info["cameras"][label]
        try:
            out[label] = make_camera(c["model"], c["params"], c["image_size"], c["max_ray_angle"], c["valid_radius"])
        except (KeyError, CameraParameterError) as exc:
            raise InputError(ds.root, f"camera {label}: unreadable stored model ({exc})") from None
    return out


def _evenly(n: int, most: int) -> list[int]:
    """``most`` indices spread evenly over range(n) (all of them when n <= most)."""
    if n <= most:
        return list(range(n))
    return sorted({int(i) for i in np.linspace(0, n - 1, most).round()})


def dataset_source(root: str | Path, max_frames: int, name: str | None = None) -> ImageSource:
    """Up to ``max_frames`` frames of a dataset folder (every camera of each), spread evenly over
    its sequences and frames; kind "adt" for ``adt-shards`` datasets, else "render"."""
    ds = Dataset(root)
    cams = stored_cameras(ds)
    pairs = [(s, t) for s in ds.sequence_ids for t in range(ds.frames(s))]
    chosen = [pairs[i] for i in _evenly(len(pairs), max_frames)]
    by_seq: dict[str, list[int]] = {}
    for s, t in chosen:
        by_seq.setdefault(s, []).append(t)
    images: dict[str, list[np.ndarray]] = {c: [] for c in ds.cameras}
    for s, ts in by_seq.items():
        seq = ds.sequence(s, min(ts), max(ts) + 1)["images"]
        for t in ts:
            for v, c in enumerate(ds.cameras):
                images[c].append(seq[t - min(ts), v])
    kind = "adt" if ds.meta.get("source") == "adt" else "render"
    return ImageSource(
        name or str(root),
        kind,
        tuple(CameraImages(c, geometry_of(cams[c]), tuple(images[c])) for c in ds.cameras),
    )


def scale_factor(path: Path, given: tuple[int, int], size: tuple[int, int], turned_ok: bool) -> int:
    """The integer area factor from ``given`` (w, h) to the comparison ``size`` (or, with
    ``turned_ok``, to it turned a quarter), else an :class:`InputError` naming both sizes."""
    for w, h in (size, size[::-1]) if turned_ok else (size,):
        f = given[0] // w if w else 0
        if f >= 1 and given == (w * f, h * f):
            return f
    raise InputError(
        path,
        f"wrong size: {given[0]}x{given[1]} images cannot be area-averaged by a whole factor to the "
        f"dataset's {size[0]}x{size[1]}",
    )


def _shrunk(camera: CameraModel, factor: int) -> CameraModel:
    if factor == 1:
        return camera
    return camera.rescale(1.0 / factor, new_size=(camera.width // factor, camera.height // factor))


def vrs_source(path: Path, target: dict[str, CameraModel], max_frames: int) -> ImageSource:
    """The SLAM frames of an Aria VRS file at the scale of the ``target`` cameras (by label)."""
    rec = open_slam_vrs(path)
    cams = []
    for label in rec.labels:
        if label not in target:
            raise InputError(path, f"the dataset has no camera {label} to compare with (it has {', '.join(target)})")
        camera = rec.rig.camera(label).camera
        factor = scale_factor(path, camera.size, target[label].size, turned_ok=True)
        small = _shrunk(camera, factor)
        frames = _evenly(len(rec.t_ns), max_frames)
        images = tuple(area_downsample(rec.image(label, i), small.size) for i in frames)
        cams.append(CameraImages(label, geometry_of(small), images))
    return ImageSource(str(path), "vrs", tuple(cams))


def shards_source(root: Path, target: dict[str, CameraModel], max_frames: int) -> ImageSource:
    """A dataset folder's frames (ADT shards) at the scale of the ``target`` cameras."""
    src = dataset_source(root, max_frames)
    cams = []
    for c in src.cameras:
        if c.label not in target:
            raise InputError(root, f"the dataset has no camera {c.label} to compare with (it has {', '.join(target)})")
        factor = scale_factor(root, c.geometry.size, target[c.label].size, turned_ok=True)
        if factor == 1:
            cams.append(c)
            continue
        ds_cam = stored_cameras(Dataset(root))[c.label]
        small = _shrunk(ds_cam, factor)
        cams.append(CameraImages(c.label, geometry_of(small), tuple(area_downsample(i, small.size) for i in c.images)))
    return ImageSource(src.name, src.kind, tuple(cams))


def png_source(folder: Path, target: dict[str, CameraModel], max_frames: int) -> ImageSource:
    """A folder of monochrome 8-bit PNGs, each as an image of a ``target`` camera (module doc)."""
    files = sorted(folder.glob("*.png"))
    if not files:
        raise InputError(folder, "holds no .png file, no dataset.json and no video.vrs")
    labels = list(target)
    images: dict[str, list[np.ndarray]] = {c: [] for c in labels}
    for f in (files[i] for i in _evenly(len(files), max_frames)):
        image = cv2.imread(str(f), cv2.IMREAD_UNCHANGED)
        if image is None:
            raise InputError(f, "not a readable PNG image")
        if image.ndim != 2 or image.dtype != np.uint8:
            raise InputError(f, f"expected a monochrome 8-bit image, got {image.dtype} with shape {image.shape}")
        label = next((c for c in labels if c in f.name), labels[0])
        size = target[label].size
        scale_factor(f, (image.shape[1], image.shape[0]), size, turned_ok=False)
        images[label].append(area_downsample(image, size))
    cams = tuple(CameraImages(c, geometry_of(target[c]), tuple(images[c])) for c in labels if images[c])
    return ImageSource(str(folder), "png", cams)


def real_source(spec: str | Path, target: dict[str, CameraModel], max_frames: int) -> ImageSource:
    """The real images named by ``spec`` (module doc) at the scale of the ``target`` cameras."""
    path = Path(spec)
    if not path.exists():
        raise InputError(path, "not found (expected an Aria VRS file, a dataset folder or a folder of PNGs)")
    if path.is_file():
        return vrs_source(path, target, max_frames)
    if (path / "dataset.json").is_file():
        return shards_source(path, target, max_frames)
    if (path / VRS_NAME).is_file():
        return vrs_source(path / VRS_NAME, target, max_frames)
    return png_source(path, target, max_frames)
