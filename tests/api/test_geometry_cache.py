"""The geometry cache: rows are plain data (a pickle in a row is never run) and the table stays
within GRIPDB_GEOMETRY_CACHE_MAX_BYTES, least recently used rows evicted first."""

from __future__ import annotations

import pickle

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import select

from gripdb.core.geometry.pipeline import PartGeometry
from gripdb.models import GeometryCache
from service.app import create_app
from tests.api.test_parts_api import upload
from tests.meshes import plate, stl_bytes
from tests.conftest import WRITE

# The 400 × 300 mm test plate at the default 2 mm pitch: a 156 × 206 raster of 22 bytes a pixel
# (height 4, normal 12, exclusion 1, boundary distance 4, gable line 1) and 20 000 mass points of
# 8 bytes: 866 992 bytes of arrays, plus a few kB of archive headers, JSON and WKB.
PLATE_ENTRY_BYTES = (22 * 156 * 206 + 8 * 20_000, 22 * 156 * 206 + 8 * 20_000 + 20_000)


class _CreatesFileWhenUnpickled:
    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (open, (str(self.path), "w"))


def _rows(session_factory):
    with session_factory() as session:
        return list(session.execute(select(GeometryCache.params_key, GeometryCache.size_bytes, GeometryCache.data)
                                    .order_by(GeometryCache.id)).all())


def test_a_pickle_in_a_cache_row_is_not_unpickled(client, session_factory, tmp_path):
    part = upload(client, stl_bytes(plate()), roughness_rz_um=2.0, mass_kg=3.0).json()["id"]
    first = client.get(f"/v1/parts/{part}/geometry", params={"diameter_mm": 40})
    assert first.status_code == 200
    marker = tmp_path / "unpickled"
    payload = pickle.dumps(_CreatesFileWhenUnpickled(marker))
    with session_factory() as session, session.begin():
        (row,) = session.execute(select(GeometryCache)).scalars().all()
        row.data = payload                   # same key and code version: the row is a hit by its key
    again = client.get(f"/v1/parts/{part}/geometry", params={"diameter_mm": 40})
    assert again.status_code == 200, again.text
    assert not marker.exists()
    assert again.json() == first.json()      # computed afresh from the mesh instead
    (row,) = _rows(session_factory)
    assert row[2] != payload                 # and the bad row replaced by readable bytes
    PartGeometry.from_bytes(row[2])


def test_the_cache_stays_within_its_bound_and_evicts_the_least_recently_used(settings, engine, session_factory,
                                                                             monkeypatch):
    from gripdb.parts import geometry as part_geometry

    analyses = []
    real_analyse = part_geometry.pipeline.analyse_part
    monkeypatch.setattr(part_geometry.pipeline, "analyse_part",
                        lambda v, f, params: analyses.append(params.edge_margin_mm) or real_analyse(v, f, params))
    bound = 2_000_000                        # two plate entries fit (≤ 2 × 886 992), three do not
    assert 2 * PLATE_ENTRY_BYTES[1] <= bound < 3 * PLATE_ENTRY_BYTES[0]
    with TestClient(create_app(settings.model_copy(update={"geometry_cache_max_bytes": bound}),
                               engine=engine)) as client:
        part = upload(client, stl_bytes(plate()), roughness_rz_um=2.0, mass_kg=3.0).json()["id"]

        def get(margin_mm):
            resp = client.get(f"/v1/parts/{part}/geometry", params={"edge_margin_mm": margin_mm},
                              headers=WRITE)   # a geometry parameter: a compute request
            assert resp.status_code == 200, resp.text
            assert resp.json()["parameters"]["edge_margin_mm"] == margin_mm

        get(5.0)
        get(6.0)
        keys = [k for k, _, _ in _rows(session_factory)]
        assert len(keys) == 2 and analyses == [5.0, 6.0]
        for _, size, data in _rows(session_factory):
            assert PLATE_ENTRY_BYTES[0] < size < PLATE_ENTRY_BYTES[1] and size == len(data)
        get(5.0)                             # a hit: 5 is now used more recently than 6
        assert analyses == [5.0, 6.0]
        get(7.0)                             # a third entry: the least recently used (6) goes
        rows = _rows(session_factory)
        assert sum(size for _, size, _ in rows) <= bound
        assert [k for k, _, _ in rows][0] == keys[0] and keys[1] not in [k for k, _, _ in rows]
        assert len(rows) == 2
        get(5.0)
        get(7.0)                             # both still cached
        assert analyses == [5.0, 6.0, 7.0]
        get(6.0)                             # evicted: computed again
        assert analyses == [5.0, 6.0, 7.0, 6.0]
        assert sum(size for _, size, _ in _rows(session_factory)) <= bound


@pytest.mark.parametrize("bound", [0, 100_000])
def test_geometry_larger_than_the_bound_is_answered_not_cached(settings, engine, session_factory, bound):
    with TestClient(create_app(settings.model_copy(update={"geometry_cache_max_bytes": bound}),
                               engine=engine)) as client:
        part = upload(client, stl_bytes(plate()), roughness_rz_um=2.0, mass_kg=3.0).json()["id"]
        resp = client.get(f"/v1/parts/{part}/geometry")
        assert resp.status_code == 200
        assert resp.json()["surface_area_mm2"] == pytest.approx(400 * 300, rel=1e-9)
    assert _rows(session_factory) == []


def test_the_bound_is_a_setting_with_a_default_of_512_mib(monkeypatch):
    from gripdb.settings import Settings

    assert Settings().geometry_cache_max_bytes == 512 * 2**20
    monkeypatch.setenv("GRIPDB_GEOMETRY_CACHE_MAX_BYTES", "1234")
    assert Settings().geometry_cache_max_bytes == 1234
    monkeypatch.setenv("GRIPDB_GEOMETRY_CACHE_MAX_BYTES", "-1")
    with pytest.raises(ValueError):
        Settings()
