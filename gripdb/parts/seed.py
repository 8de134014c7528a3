"""Seeding the example part (a car-door-like panel) into an empty parts table."""

from __future__ import annotations

from sqlalchemy import func, select

from gripdb.models import Part

EXAMPLE_NAME = "example car door (synthetic)"
#: mass of the example door skin; roughness within the default leakage table's first range
EXAMPLE_MASS_KG = 6.0
EXAMPLE_ROUGHNESS_RZ_UM = 2.0


def seed_example_part(settings, session_factory, *, quiet: bool = False) -> int | None:
    """Store the example part when the parts table is empty; its id, or None when none was stored.

    A configuration that refuses the example (``GRIPDB_MAX_MESH_FACES`` below its face count)
    skips it with a warning on stderr: the operator's limit stands, and the service still starts
    (it crashed ``gripdb serve`` before)."""
    import sys

    from gripdb.core.geometry.example_part import example_part_stl_bytes
    from gripdb.errors import GripdbError
    from gripdb.parts import service as parts

    with session_factory() as session, session.begin():
        if session.execute(select(func.count()).select_from(Part)).scalar_one():
            return None
        try:
            part, _ = parts.create_part(session, data=example_part_stl_bytes(), file_type="stl", name=EXAMPLE_NAME,
                                        units="mm", roughness_rz_um=EXAMPLE_ROUGHNESS_RZ_UM,
                                        mass_kg=EXAMPLE_MASS_KG, max_faces=settings.max_mesh_faces)
        except GripdbError as exc:
            print(f"gripdb: warning: the example part was not loaded: {exc.detail}", file=sys.stderr)
            return None
        if not quiet:
            print(f"gripdb: loaded the example part as part {part.id} ({part.face_count} faces)")
        return int(part.id)


def precompute_example_geometry(session_factory, part_id: int, *, quiet: bool = False) -> float:
    """Compute and cache part ``part_id``'s geometry under its default parameters (what its preview
    and a job without geometry options use), so that a new service's first preview of the example
    part is read from the cache: the door's analysis takes ≈ 2 s, the preview from the cache
    ≈ 0.7 s (bench/bench_page.py). Returns the seconds it took."""
    import time

    from gripdb.parts import geometry
    from gripdb.parts import service as parts

    start = time.perf_counter()
    with session_factory() as session, session.begin():
        part = parts.get_part(session, part_id)
        geometry.analysed(session, part, geometry.params_for(part, {}))
    took = time.perf_counter() - start
    if not quiet:
        print(f"gripdb: computed the example part's geometry for its first preview ({took:.1f} s)")
    return took
