"""SMPL / SMPL-X model files are read without running code from them (issue 30, item 2).

A crafted pickle (``os.system`` through ``__reduce__``, the attack of a shared "model file")
is refused naming the file and the class, by the reader and by ``render --body smpl``, and
its command never runs; the classes the official files hold (numpy arrays, scipy sparse
matrices, chumpy arrays, Python 2's ``copy_reg._reconstructor``) load, chumpy's as numpy.
"""

from __future__ import annotations

import io
import os
import pickle
import sys
import types
import zipfile
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse
from click.testing import CliRunner

from simxr_data.body.model_pickle import numeric_arrays, read_model_file
from simxr_data.cli import main
from simxr_data.errors import InputError
from tests.conftest import SHARED

ADT_SAMPLE = SHARED / "data" / "adt_sample"


class _Evil:
    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def _evil_pickle(path: Path, marker: Path) -> Path:
    with open(path, "wb") as f:
        pickle.dump({"v_template": np.zeros((3, 3)), "f": _Evil(marker)}, f, protocol=2)
    return path


def _evil_npz(path: Path, marker: Path) -> Path:
    """An npz whose member is a pickled object array holding the crafted object."""
    member = io.BytesIO()
    obj = np.empty((), dtype=object)
    obj[()] = _Evil(marker)
    np.lib.format.write_array(member, obj, allow_pickle=True)
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("v_template.npy", _npy(np.zeros((3, 3))))
        archive.writestr("joint2num.npy", member.getvalue())
    return path


def _npy(array: np.ndarray) -> bytes:
    out = io.BytesIO()
    np.lib.format.write_array(out, array)
    return out.getvalue()


@pytest.mark.parametrize("write", [_evil_pickle, _evil_npz])
def test_a_crafted_model_file_is_refused_without_running_it(tmp_path, write):
    marker = tmp_path / "pwned"
    file = write(tmp_path / ("SMPL_NEUTRAL.pkl" if write is _evil_pickle else "SMPL_NEUTRAL.npz"), marker)
    with pytest.raises(InputError) as err:
        read_model_file(file)
    message = str(err.value)
    assert message.startswith(str(file)) and "\n" not in message
    assert "posix.system" in message or "os.system" in message
    assert not marker.exists()


def test_render_refuses_a_crafted_smpl_file_in_one_line(tmp_path):
    pytest.importorskip("smplx")
    marker = tmp_path / "pwned"
    file = _evil_pickle(tmp_path / "evil.pkl", marker)
    out = tmp_path / "ds"
    args = ["render", "--out", str(out), "--body", "smpl", "--body-model", str(file), "--sequences", "1"]
    result = CliRunner().invoke(main, [*args, "--frames-per-sequence", "4", "--render-size", "160x120", "--quiet"])
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {file}: holds a pickled posix.system"), lines
    assert not marker.exists()
    assert not out.exists() or not any(out.iterdir())  # nothing half-written


@pytest.mark.skipif(not ADT_SAMPLE.is_dir(), reason="../shared/data/adt_sample not present")
def test_fit_smpl_refuses_a_crafted_smpl_file_in_one_line(tmp_path):
    pytest.importorskip("smplx")
    marker = tmp_path / "pwned"
    file = _evil_pickle(tmp_path / "SMPL_NEUTRAL.pkl", marker)
    lib = tmp_path / "lib"
    args = ["fit-smpl", str(ADT_SAMPLE), "--out", str(lib), "--body-model", str(file), "--workers", "1"]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert lines[-1].startswith(f"error: {file}: holds a pickled posix.system"), lines
    assert sum(line.startswith("error:") for line in lines) == 1 and "Traceback" not in result.stderr
    assert not marker.exists()
    assert not lib.exists() or not any(lib.iterdir())


def test_other_classes_are_refused_by_name(tmp_path):
    from collections import OrderedDict

    file = tmp_path / "model.pkl"
    file.write_bytes(pickle.dumps({"weights": OrderedDict(a=1)}, protocol=2))
    with pytest.raises(InputError, match=r"model\.pkl: holds a pickled collections\.OrderedDict"):
        read_model_file(file)


@pytest.fixture()
def chumpy_module():
    """A stand-in ``chumpy.ch.Ch`` to write pickles as chumpy does (chumpy itself is not installed)."""

    class Ch:
        def __init__(self, x):
            self.x = x
            self._cache = {"r": None}

        def __getstate__(self):
            return dict(self.__dict__)

    pkg, sub = types.ModuleType("chumpy"), types.ModuleType("chumpy.ch")
    Ch.__module__, Ch.__qualname__ = "chumpy.ch", "Ch"
    sub.Ch, pkg.ch = Ch, sub
    saved = {k: sys.modules.get(k) for k in ("chumpy", "chumpy.ch")}
    sys.modules.update({"chumpy": pkg, "chumpy.ch": sub})
    yield Ch
    for k, v in saved.items():
        if v is None:
            sys.modules.pop(k, None)
        else:
            sys.modules[k] = v


@pytest.mark.parametrize("protocol", [0, 2, 4, 5])
def test_the_official_files_classes_load(tmp_path, chumpy_module, protocol):
    """numpy arrays and scalars, a csc_matrix J_regressor and chumpy shapedirs, in the
    protocols of Python 2 (0, 2) and 3 (4, 5); chumpy's become numpy arrays."""
    rng = np.random.default_rng(0)
    shapedirs = rng.normal(size=(6, 3, 10))
    regressor = scipy.sparse.random(24, 6, density=0.3, format="csc", random_state=1)
    model = {
        "v_template": rng.normal(size=(6, 3)).astype(np.float32),
        "shapedirs": chumpy_module(shapedirs),
        "J_regressor": regressor,
        "kintree_table": np.array([[-1, 0], [0, 1]], dtype=np.int64),
        "bs_type": "lrotmin",
        "scale": np.float64(1.5),
    }
    file = tmp_path / "SMPL_NEUTRAL.pkl"
    file.write_bytes(pickle.dumps(model, protocol=protocol))
    sys.modules.pop("chumpy.ch")  # the reader must not need chumpy
    data = read_model_file(file)
    assert isinstance(data["shapedirs"], np.ndarray) and np.array_equal(data["shapedirs"], shapedirs)
    assert scipy.sparse.issparse(data["J_regressor"])
    assert np.array_equal(data["J_regressor"].toarray(), regressor.toarray())
    assert np.array_equal(data["v_template"], model["v_template"]) and data["v_template"].dtype == np.float32
    assert data["bs_type"] == "lrotmin" and data["scale"] == 1.5
    clean = numeric_arrays(data)
    assert np.array_equal(clean["J_regressor"], regressor.toarray()) and "bs_type" in clean


def test_npz_members_load_as_numpy_does(tmp_path):
    arrays = {
        "v_template": np.arange(12.0).reshape(4, 3),
        "f": np.asfortranarray(np.arange(6, dtype=np.int32).reshape(2, 3)),
    }
    file = tmp_path / "SMPLX_NEUTRAL.npz"
    np.savez_compressed(file, **arrays, joint2num=np.array({"pelvis": 0}, dtype=object))
    data = read_model_file(file)
    for key, value in arrays.items():
        assert np.array_equal(data[key], value) and data[key].dtype == value.dtype
    assert data["joint2num"].item() == {"pelvis": 0}  # a plain dict in an object array is data
    assert "joint2num" not in numeric_arrays(data)
