"""The cup layout of a finished dimensioning as a 3D model for CAD (GLB, STL).

:func:`layout_mesh` / :func:`layout_stl` / :func:`layout_glb` — the part in its original
coordinates plus one cylinder per cup standing on the touched surface point, axis along the
cup normal (from the part towards the gripper).

Pure functions of the stored mesh and placement (no web framework, no ORM).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from gripdb.reports.colours import PART_RGB, rgba, surface_class_rgb


def _unit(vector) -> np.ndarray:
    v = np.asarray(vector, dtype=float).reshape(3)
    norm = float(np.linalg.norm(v))
    if not (np.isfinite(norm) and norm > 0):
        raise ValueError(f"cup normal {vector!r} is not a finite non-zero vector")
    return v / norm


def cup_cylinder(position_mm, normal, diameter_mm: float, *, height_mm: float = 20.0, sections: int = 48):
    """A closed cylinder of ``diameter_mm`` whose base disc is centred on ``position_mm`` (3,) and
    whose axis points along ``normal`` (3,) for ``height_mm`` — a cup standing on the surface.
    ``4 · sections`` faces (side quads as two triangles, two fan caps)."""
    import trimesh

    if not (math.isfinite(diameter_mm) and diameter_mm > 0 and math.isfinite(height_mm) and height_mm > 0):
        raise ValueError("cup diameter and height must be finite and > 0")
    p = np.asarray(position_mm, dtype=float).reshape(3)
    if not np.isfinite(p).all():
        raise ValueError(f"cup position {position_mm!r} is not finite")
    # trimesh's cylinder is centred on the origin along +z: lift it by h/2, turn +z onto the normal, move it
    lift = trimesh.transformations.translation_matrix([0.0, 0.0, height_mm / 2])
    turn = trimesh.geometry.align_vectors([0.0, 0.0, 1.0], _unit(normal))
    move = trimesh.transformations.translation_matrix(p)
    return trimesh.creation.cylinder(radius=diameter_mm / 2, height=height_mm, sections=sections,
                                     transform=move @ turn @ lift)


def _layout_parts(vertices, faces, cups, diameter_mm, cup_height_mm, sections):
    import trimesh

    part = trimesh.Trimesh(np.asarray(vertices, dtype=float), np.asarray(faces, dtype=np.int64), process=False)
    part.visual.face_colors = rgba(PART_RGB)
    pieces = [("part", part)]
    for i, cup in enumerate(cups, start=1):
        cyl = cup_cylinder(cup["position_mm"], cup["normal"], float(diameter_mm), height_mm=cup_height_mm,
                           sections=sections)
        cyl.visual.face_colors = rgba(surface_class_rgb(cup.get("surface_class")))
        pieces.append((f"cup-{i}", cyl))
    return pieces


def layout_mesh(vertices, faces, cups: list[dict[str, Any]], diameter_mm: float, *, cup_height_mm: float = 20.0,
                sections: int = 48):
    """The part plus one cylinder per cup, as one ``trimesh.Trimesh`` in the part's original coordinates (mm).

    vertices : (V, 3) float mm; faces : (F, 3) int — the stored mesh, unchanged
    cups : ``placement.cups`` entries ({position_mm (3,), normal (3,) from the part towards the
    gripper, surface_class}); diameter_mm : the cups' diameter.
    Faces: the F part faces first (same order), then ``4 · sections`` per cup in the order of ``cups``.
    Face colours: the part grey, each cup its surface-class colour.
    """
    import trimesh

    pieces = _layout_parts(vertices, faces, cups, diameter_mm, cup_height_mm, sections)
    return trimesh.util.concatenate([mesh for _, mesh in pieces])


def layout_stl(vertices, faces, cups: list[dict[str, Any]], diameter_mm: float, *, cup_height_mm: float = 20.0,
               sections: int = 48) -> bytes:
    """:func:`layout_mesh` as binary STL (mm, original coordinates)."""
    mesh = layout_mesh(vertices, faces, cups, diameter_mm, cup_height_mm=cup_height_mm, sections=sections)
    return mesh.export(file_type="stl")


def layout_glb(vertices, faces, cups: list[dict[str, Any]], diameter_mm: float, *, cup_height_mm: float = 20.0,
               sections: int = 48) -> bytes:
    """The layout as binary glTF: one node ``part`` and one node ``cup-<i>`` per cup.

    The vertex buffers hold the original coordinates in mm; every node carries the scale 0.001,
    because glTF's unit is the metre (a viewer shows the part at its real size).
    """
    import trimesh

    scene = trimesh.Scene()
    to_metres = np.diag([1e-3, 1e-3, 1e-3, 1.0])
    for name, mesh in _layout_parts(vertices, faces, cups, diameter_mm, cup_height_mm, sections):
        scene.add_geometry(mesh, geom_name=name, node_name=name, transform=to_metres)
    return scene.export(file_type="glb")
