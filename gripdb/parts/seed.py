"""Seeding the example part (a car-door-like panel) into an empty parts table."""

from __future__ import annotations

from sqlalchemy import func, select

from gripdb.models import Part

EXAMPLE_NAME = "example car door (synthetic)"
#: mass of the example door skin; roughness within the default leakage table's first range
EXAMPLE_MASS_KG = 6.0
EXAMPLE_ROUGHNESS_RZ_UM = 2.0


def seed_example_part(settings, session_factory, *, quiet: bool = False) -> None:
    from gripdb.core.geometry.example_part import example_part_stl_bytes
    from gripdb.parts import service as parts

    with session_factory() as session, session.begin():
        if session.execute(select(func.count()).select_from(Part)).scalar_one():
            return
        part, _ = parts.create_part(session, data=example_part_stl_bytes(), file_type="stl", name=EXAMPLE_NAME,
                                    units="mm", roughness_rz_um=EXAMPLE_ROUGHNESS_RZ_UM, mass_kg=EXAMPLE_MASS_KG,
                                    max_faces=settings.max_mesh_faces)
        if not quiet:
            print(f"gripdb: loaded the example part as part {part.id} ({part.face_count} faces)")
