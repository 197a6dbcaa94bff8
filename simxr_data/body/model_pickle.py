"""Reading SMPL / SMPL-X model files (``.pkl``, ``.npz``) without running code from them.

The official model files are pickles (SMPL's a Python 2 one) or npz archives whose
members may be pickled object arrays. Python's unpickler imports and calls whatever
a pickle names, so a crafted "model file" could run any code. Here every global a
pickle names must be one of the classes the official files hold:

* numpy arrays, dtypes and scalars (``numpy.core.multiarray._reconstruct``,
  ``numpy.ndarray``, ``numpy.dtype``, ``numpy.core.multiarray.scalar``, numpy 2's
  ``numpy._core`` names and protocol 5's ``_frombuffer``);
* scipy's sparse matrices (SMPL's ``J_regressor`` is a ``csc_matrix``), under any of
  scipy's module paths, rebuilt as the installed scipy's class;
* chumpy arrays (``chumpy.ch.Ch``: SMPL's ``shapedirs`` in files of the SMPLify era),
  rebuilt as the numpy array they hold, without chumpy;
* ``copy_reg._reconstructor`` and ``object``, with which Python 2 pickles such objects,
  and ``_codecs.encode`` (latin-1 only), with which protocol 2 pickles bytes.

Anything else is a one-line :class:`~simxr_data.errors.InputError` naming the file and
the class, raised before that class is imported.
"""

from __future__ import annotations

import copyreg
import io
import pickle
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse

from ..errors import InputError

_NUMPY = {
    ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "_reconstruct"),
    ("numpy.core.multiarray", "scalar"),
    ("numpy._core.multiarray", "scalar"),
    ("numpy.core.numeric", "_frombuffer"),
    ("numpy._core.numeric", "_frombuffer"),
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
}
_SPARSE = {"csc_matrix", "csr_matrix", "coo_matrix", "csc_array", "csr_array", "coo_array"}


def _latin1_bytes(text: str, encoding: str = "latin1") -> bytes:
    """``_codecs.encode`` as protocol 2 pickles use it for bytes (latin-1 only)."""
    if encoding not in ("latin1", "latin-1"):
        raise _Refused("_codecs", f"encode with {encoding!r}")
    return text.encode("latin1")


_PYTHON = {
    ("copy_reg", "_reconstructor"): copyreg._reconstructor,
    ("copyreg", "_reconstructor"): copyreg._reconstructor,
}
_PYTHON.update(
    {("__builtin__", "object"): object, ("builtins", "object"): object, ("_codecs", "encode"): _latin1_bytes}
)


class _Chumpy:
    """Stands in for ``chumpy.ch.Ch`` while unpickling: keeps its state, whose ``x`` is the array."""

    def __setstate__(self, state: Any) -> None:
        self.state = state


class _Refused(Exception):
    def __init__(self, module: str, name: str):
        super().__init__(f"{module}.{name}")


class _ModelUnpickler(pickle.Unpickler):
    """An unpickler that resolves only the globals of the module doc."""

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) in _PYTHON:
            return _PYTHON[(module, name)]
        if (module, name) in _NUMPY or (module == "numpy.dtypes" and name.endswith("DType")):
            return super().find_class(module, name)
        if module.split(".")[:2] == ["scipy", "sparse"] and name in _SPARSE:
            return getattr(scipy.sparse, name)
        if (module, name) == ("chumpy.ch", "Ch"):
            return _Chumpy
        raise _Refused(module, name)


def _unchumpy(value: Any) -> Any:
    """``value`` with chumpy stand-ins replaced by their numpy arrays (dicts and lists walked)."""
    if isinstance(value, _Chumpy):
        state = value.state if isinstance(value.state, dict) else {}
        if "x" not in state:
            raise ValueError("a chumpy object without an array ('x')")
        return np.asarray(_unchumpy(state["x"]))
    if isinstance(value, dict):
        return {k: _unchumpy(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(_unchumpy(v) for v in value)
    if isinstance(value, np.ndarray) and value.dtype.hasobject:
        out = np.empty(value.shape, dtype=object)
        for i, v in np.ndenumerate(value):
            out[i] = _unchumpy(v)
        return out
    return value


def _unpickle(file: Path, stream) -> Any:
    try:
        return _unchumpy(_ModelUnpickler(stream, encoding="latin1").load())  # SMPL's files are Python 2 pickles
    except _Refused as exc:
        raise InputError(
            file,
            f"holds a pickled {exc}, which no SMPL/SMPL-X model file holds; refused without loading it "
            "(unpickling it could run code)",
        ) from None


def _npz_member(file: Path, stream) -> np.ndarray:
    """One ``.npy`` member of an npz archive; an object array's pickle through the restricted unpickler."""
    version = np.lib.format.read_magic(stream)
    if version == (1, 0):
        shape, fortran, dtype = np.lib.format.read_array_header_1_0(stream)
    else:
        shape, fortran, dtype = np.lib.format.read_array_header_2_0(stream)
    if dtype.hasobject:
        return np.asarray(_unpickle(file, stream))
    data = np.frombuffer(bytearray(stream.read()), dtype=dtype, count=int(np.prod(shape)))
    return data.reshape(shape[::-1]).T if fortran else data.reshape(shape)


def read_model_file(file: str | Path) -> dict[str, Any]:
    """The arrays of an SMPL / SMPL-X model file (``.pkl`` or ``.npz``), read without running
    code from it (module doc): numpy arrays, scipy sparse matrices, and chumpy arrays as numpy.
    A pickled class outside the module doc's list, or a file that is not a model file, is an
    :class:`~simxr_data.errors.InputError`."""
    file = Path(file)
    try:
        if file.suffix == ".npz":
            with zipfile.ZipFile(file) as archive:
                data = {}
                for member in archive.namelist():
                    with archive.open(member) as f:
                        data[member.removesuffix(".npy")] = _npz_member(file, io.BytesIO(f.read()))
        else:
            with open(file, "rb") as f:
                data = _unpickle(file, f)
    except InputError:
        raise
    except Exception as exc:  # noqa: BLE001 - a damaged file fails in many ways
        raise InputError(file, f"not a readable model file ({type(exc).__name__}: {exc})") from None
    if not isinstance(data, dict):
        raise InputError(file, f"not a model file: it holds a {type(data).__name__}, not a dict of arrays")
    return data


def numeric_arrays(data: dict[str, Any]) -> dict[str, np.ndarray]:
    """The entries of ``data`` as plain numeric numpy arrays (sparse matrices made dense;
    object entries such as SMPL-X's name tables dropped): what a pickle-free npz can hold."""
    out = {}
    for key, value in data.items():
        if hasattr(value, "toarray"):  # a scipy sparse matrix
            value = value.toarray()
        array = np.asarray(value)
        if not array.dtype.hasobject:
            out[key] = array
    return out
