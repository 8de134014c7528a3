"""Small meshes for API tests, built independently of the code under test."""

from __future__ import annotations

import io

import numpy as np
import trimesh


def plate(width_mm: float = 400.0, height_mm: float = 300.0, step_mm: float = 10.0) -> trimesh.Trimesh:
    """A flat single-sheet rectangle in z = 0 centred on the origin, triangulated on a grid."""
    xs = np.arange(-width_mm / 2, width_mm / 2 + 1e-9, step_mm)
    ys = np.arange(-height_mm / 2, height_mm / 2 + 1e-9, step_mm)
    xx, yy = np.meshgrid(xs, ys)
    vertices = np.column_stack([xx.ravel(), yy.ravel(), np.zeros(xx.size)])
    nx = len(xs)
    faces = []
    for i in range(len(ys) - 1):
        for j in range(nx - 1):
            a, b, c, d = i * nx + j, i * nx + j + 1, (i + 1) * nx + j, (i + 1) * nx + j + 1
            faces += [[a, b, d], [a, d, c]]
    return trimesh.Trimesh(vertices, np.array(faces), process=False)


def stl_bytes(mesh: trimesh.Trimesh) -> bytes:
    buf = io.BytesIO()
    mesh.export(buf, file_type="stl")
    return buf.getvalue()
