"""Batched linear blend skinning of a :class:`RiggedBody` over the 24 joints.

The bind-pose data is folded once into ``Q_j = sum_k w_vk C_j (x_v - b_j)``
(per joint, per vertex) so that posing T frames is one matrix product:
``v[t] = sum_j G_j[t] Q_j + W p[t]`` (see :mod:`simxr_data.body.model`).
All in float32 torch on the CPU, on one thread (so every process computes the
same bits); positions in metres, world frame. Vertex normals (area-weighted
face normals) are one sparse product too: the vertex-face incidence matrix
times the face normals of all frames at once (scipy, single-threaded).
"""

from __future__ import annotations

import contextlib

import numpy as np
import scipy.sparse
import torch

from ..skeleton import NUM_JOINTS
from .model import RiggedBody


@contextlib.contextmanager
def _one_thread():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


class Skinner:
    """Poses one body's mesh; construct once per body and reuse."""

    def __init__(self, body: RiggedBody):
        bind = body.bind_vertices
        V, K = body.skin_joints.shape
        q = np.zeros((NUM_JOINTS, V, 3))
        for k in range(K):
            j = body.skin_joints[:, k]
            local = np.einsum("vab,vb->va", body.canonical_rotations[j], bind - body.bind_joints[j])
            q[j, np.arange(V)] += body.skin_weights[:, k : k + 1] * local  # (j, v) pairs unique within k
        # [(j, b), V]: row j*3+b holds Q_j[:, b]
        self._q = torch.from_numpy(q.transpose(0, 2, 1).reshape(NUM_JOINTS * 3, V).astype(np.float32))
        self._w = torch.from_numpy(body.dense_weights().astype(np.float32))  # [V, 24]
        self.faces = np.ascontiguousarray(body.faces, dtype=np.int64)
        self.num_vertices = V
        F = len(self.faces)
        # [V, F]: 1 where vertex v is a corner of face f
        self._incidence = scipy.sparse.csr_matrix(
            (np.ones(3 * F, np.float32), (self.faces.T.ravel(), np.tile(np.arange(F), 3))), shape=(V, F)
        )
        self._incidence.sum_duplicates()

    def skin(self, rotations: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """Posed vertices [T, V, 3] (float32) from global joint rotations [T, 24, 3, 3]
        and joint positions [T, 24, 3] (world frame, m)."""
        G = torch.from_numpy(np.ascontiguousarray(rotations, dtype=np.float32))
        p = torch.from_numpy(np.ascontiguousarray(positions, dtype=np.float32))
        T = G.shape[0]
        g = G.permute(0, 2, 1, 3).reshape(T, 3, NUM_JOINTS * 3)  # [t, a, (j, b)]
        with torch.no_grad(), _one_thread():
            v = torch.matmul(g, self._q).transpose(1, 2)  # [T, V, 3]
            v = v + torch.matmul(self._w, p)
        return v.numpy()

    def normals(self, vertices: np.ndarray, chunk: int = 10) -> np.ndarray:
        """Unit vertex normals [T, V, 3] (area-weighted face normals) of posed vertices [T, V, 3],
        ``chunk`` frames at a time (a working set of a few MB, about 20 % faster than all at
        once when other processes share the caches)."""
        if len(vertices) > chunk:
            return np.concatenate(
                [self.normals(vertices[i : i + chunk], chunk) for i in range(0, len(vertices), chunk)]
            )
        T, V, _ = vertices.shape
        w = np.ascontiguousarray(np.asarray(vertices, dtype=np.float32).transpose(1, 0, 2))  # [V, T, 3]
        f = self.faces
        a = w[f[:, 0]]
        e1, e2 = w[f[:, 1]] - a, w[f[:, 2]] - a  # [F, T, 3]
        fn = np.empty_like(e1)  # e1 x e2, |fn| = 2 area (np.cross is several times slower)
        fn[..., 0] = e1[..., 1] * e2[..., 2] - e1[..., 2] * e2[..., 1]
        fn[..., 1] = e1[..., 2] * e2[..., 0] - e1[..., 0] * e2[..., 2]
        fn[..., 2] = e1[..., 0] * e2[..., 1] - e1[..., 1] * e2[..., 0]
        n = (self._incidence @ fn.reshape(len(f), T * 3)).reshape(V, T, 3)
        n /= np.maximum(np.sqrt(np.einsum("vti,vti->vt", n, n)), np.float32(1e-12))[..., None]
        return np.ascontiguousarray(n.transpose(1, 0, 2))


def rest_vertices(body: RiggedBody) -> np.ndarray:
    """``body``'s mesh in its skeleton's rest (T-) pose, pelvis joint at the origin, [V, 3] (m)."""
    rest = body.skeleton.rest_positions()
    eye = np.broadcast_to(np.eye(3), (1, NUM_JOINTS, 3, 3))
    return Skinner(body).skin(eye, rest[None])[0]
