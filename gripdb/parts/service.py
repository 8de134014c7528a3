"""Storing parts and serving their derived geometry.

The upload is parsed in a child process with a memory cap (one hostile file cannot take the
API down); the original bytes and the parsed mesh (compressed npz) are stored; derived
geometry is cached per (part, geometry parameters, code version)."""

from __future__ import annotations

import hashlib
import io
import json
from typing import Any

import numpy as np
from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from gripdb.provenance import geometry_version
from gripdb.core.geometry import mesh_io
from gripdb.errors import Conflict, InvalidInput, NotFound
from gripdb.models import GeometryCache, Part, PartFile

GRIP_SIDES = ("auto", "+z", "-z")


def mesh_to_npz(vertices: np.ndarray, faces: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.savez_compressed(buf, vertices=np.asarray(vertices, dtype=np.float64),
                        faces=np.asarray(faces, dtype=np.int32 if len(vertices) < 2**31 else np.int64))
    return buf.getvalue()


def mesh_from_npz(data: bytes) -> tuple[np.ndarray, np.ndarray]:
    with np.load(io.BytesIO(data)) as npz:
        return npz["vertices"], npz["faces"].astype(np.int64)


def find_by_sha(session: Session, sha256: str) -> Part | None:
    return session.execute(select(Part).where(Part.sha256 == sha256)).scalars().first()


def create_part(session: Session, *, data: bytes, file_type: str, name: str, units: str,
                roughness_rz_um: float | None = None, mass_kg: float | None = None,
                center_of_mass_mm: list[float] | None = None, grip_side: str = "auto",
                max_faces: int = 4_000_000, in_subprocess: bool = True) -> tuple[Part, bool]:
    """Store a part; returns (part, created). The same bytes again return the stored part."""
    if grip_side not in GRIP_SIDES:
        raise InvalidInput(f"grip_side must be one of {GRIP_SIDES}",
                           errors=[{"field": "grip_side", "value": grip_side, "problem": f"one of {GRIP_SIDES}"}])
    sha = mesh_io.sha256_hex(data)
    existing = find_by_sha(session, sha)
    if existing is not None:
        return existing, False
    ft = mesh_io.normalise_file_type(file_type)
    loader = mesh_io.load_mesh_in_subprocess if in_subprocess else mesh_io.load_mesh
    vertices, faces = loader(data, ft, units, max_faces)
    if center_of_mass_mm is not None:
        _check_center_of_mass(center_of_mass_mm, vertices)
    part = Part(name=name, sha256=sha, file_type=ft, units=units, size_bytes=len(data),
                face_count=int(len(faces)), vertex_count=int(len(vertices)), roughness_rz_um=roughness_rz_um,
                mass_kg=mass_kg, center_of_mass_mm=center_of_mass_mm, grip_side=grip_side, summary={})
    try:
        with session.begin_nested():
            session.add(part)
            session.flush()
            session.add(PartFile(part_id=part.id, data=bytes(data), mesh_npz=mesh_to_npz(vertices, faces)))
            session.flush()
    except IntegrityError:
        # the same bytes were stored concurrently: answer with that part
        existing = find_by_sha(session, sha)
        if existing is None:
            raise
        return existing, False
    return part, True


def upload_part(session: Session, *, data: bytes, file_type: str, name: str, units: str | None = None,
                roughness_rz_um: float | None = None, mass_kg: float | None = None,
                center_of_mass_mm: list[float] | None = None, grip_side: str | None = None,
                max_faces: int = 4_000_000, in_subprocess: bool = True) -> tuple[Part, bool]:
    """An upload (``POST /v1/parts``, ``gripdb dimension PART_FILE``): (part, created). The
    optional fields are None where the caller did not give them (then the defaults: mm, auto).
    The same bytes again return the stored part, unless a field given with them differs from the
    stored part's: :class:`Conflict` (:func:`same_as_stored`)."""
    part, created = create_part(session, data=data, file_type=file_type, name=name, units=units or "mm",
                                roughness_rz_um=roughness_rz_um, mass_kg=mass_kg, center_of_mass_mm=center_of_mass_mm,
                                grip_side=grip_side or "auto", max_faces=max_faces, in_subprocess=in_subprocess)
    if not created:
        # a STEP file declares its own unit, which wins over ``units``: not a difference
        given_units = None if part.file_type == "step" else units
        same_as_stored(part, {"units": given_units, "roughness_rz_um": roughness_rz_um, "mass_kg": mass_kg,
                              "center_of_mass_mm": center_of_mass_mm, "grip_side": grip_side})
    return part, created


def same_as_stored(part: Part, given: dict[str, Any]) -> None:
    """:class:`Conflict` when the same bytes come with other values than the stored part has
    (``given``: field → value, None where not given): they were dropped without a word (the same
    file in m instead of mm is a part 1000 times larger). The name is not compared: a file is
    often uploaded again under another name. Each error entry names the field, the value given,
    the ``stored`` one and the stored part's ``part_id``."""
    differ = [{"field": field, "value": value, "problem": f"part {part.id} (the same bytes) has {getattr(part, field)!r}",
               "stored": getattr(part, field), "part_id": part.id}
              for field, value in given.items() if value is not None and value != getattr(part, field)]
    if differ:
        fields = ", ".join(d["field"] for d in differ)
        raise Conflict(f"these bytes are stored as part {part.id} with other {fields}; the stored part is kept "
                       "unchanged. Upload without those fields to use it as stored, or delete it first",
                       errors=differ)


def _check_center_of_mass(center_of_mass_mm: list[float], vertices: np.ndarray) -> None:
    """The centre of mass of a body lies in the convex hull of its material, so near the bounding
    box of its surface mesh; one far outside (1e308, or 1 000 km off a 60 mm part, both accepted
    before) is a wrong unit or a typo, and broke every later step. The slack is a quarter of the
    largest side: a mesh is often one surface of a sheet part (the example door, a plate at
    z = 0), whose centre of mass lies off that surface by half the sheet's thickness."""
    low, high = vertices.min(axis=0), vertices.max(axis=0)
    slack = 0.25 * float((high - low).max())
    com = np.asarray(center_of_mass_mm, dtype=float)
    if np.all(com >= low - slack) and np.all(com <= high + slack):
        return
    raise InvalidInput(
        f"center_of_mass_mm {[float(v) for v in com]} lies outside the part's bounding box "
        f"{[round(float(v), 3) for v in low]}–{[round(float(v), 3) for v in high]} mm: a centre of mass "
        "lies within the part (give it in mm, in the file's coordinate system)",
        errors=[{"field": "center_of_mass_mm", "value": [float(v) for v in com],
                 "problem": "outside the part's bounding box",
                 "limit": {"min": [float(v) for v in low - slack], "max": [float(v) for v in high + slack]}}])


def list_parts(session: Session, limit: int, offset: int) -> tuple[list[Part], int]:
    total = session.execute(select(func.count()).select_from(Part)).scalar_one()
    rows = session.execute(select(Part).order_by(Part.id).limit(limit).offset(offset)).scalars().all()
    return list(rows), total


def get_part(session: Session, part_id: int, *, field: str = "part_id") -> Part:
    part = session.get(Part, part_id)
    if part is None:
        raise NotFound(f"part {part_id} does not exist", errors=[{"field": field, "value": part_id}])
    return part


def delete_part(session: Session, part: Part) -> None:
    from gripdb.models import Base

    jobs = Base.metadata.tables.get("dimensionings")
    if jobs is not None:
        count = session.execute(select(func.count()).select_from(jobs).where(jobs.c.part_id == part.id)).scalar_one()
        if count:
            raise Conflict(f"part {part.id} has {count} dimensioning job(s); their results refer to it",
                           errors=[{"field": "part_id", "value": part.id, "problem": f"{count} dimensionings"}])
    session.execute(GeometryCache.__table__.delete().where(GeometryCache.part_id == part.id))
    session.execute(PartFile.__table__.delete().where(PartFile.part_id == part.id))
    session.delete(part)
    session.flush()


def stored_mesh_npz(session: Session, part: Part) -> bytes:
    return session.execute(select(PartFile.mesh_npz).where(PartFile.part_id == part.id)).scalar_one()


def load_mesh(session: Session, part: Part) -> tuple[np.ndarray, np.ndarray]:
    return mesh_from_npz(stored_mesh_npz(session, part))


def params_key(params_dict: dict[str, Any]) -> str:
    """Cache key of derived geometry: the parameters and the code version."""
    blob = json.dumps({"params": params_dict, "code": geometry_version()}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()
