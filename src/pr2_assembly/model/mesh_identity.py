"""Which meshes are the same shape: :func:`mesh_key`, for the planners' memories and groupings.

Two parts read from the same file (a table's legs) have the same vertices; two built apart (a
mesh moved to its centre in another order of sums) can differ in the last bits of a float. A
key of the raw float64 bytes would then make a plan hang on those bits (which parts count as
alike), so the vertices are rounded first.
"""

from __future__ import annotations

import hashlib

import numpy as np
import trimesh

KEY_DECIMALS = 6
"""Vertices are rounded to this many decimals of a metre (a micrometre) before hashing."""


def mesh_key(mesh: trimesh.Trimesh) -> str:
    """SHA-1 hex of ``mesh``'s vertices rounded to :data:`KEY_DECIMALS` (``-0.0`` made ``0.0``)
    and its faces (int64): equal for meshes that differ only below a micrometre."""
    vertices = np.round(np.asarray(mesh.vertices, dtype=np.float64), KEY_DECIMALS) + 0.0
    digest = hashlib.sha1(np.ascontiguousarray(vertices).tobytes())
    digest.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    return digest.hexdigest()
