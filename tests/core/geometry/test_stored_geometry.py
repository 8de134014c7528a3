"""PartGeometry.to_bytes / from_bytes: the cache's and the workers' format, plain arrays and
JSON, never unpickled."""

from __future__ import annotations

import dataclasses
import io
import json
import numbers
import pickle
import zipfile

import numpy as np
import pytest
import shapely

from gripdb.core.geometry import GeometryParams, analyse_part, load_mesh, placement_grid
from gripdb.core.geometry.example_part import example_part_stl_bytes
from gripdb.core.geometry.pipeline import STORED_FORMAT, PartGeometry, StoredGeometryError
from gripdb.core.types import SURFACE_CLASSES

from .meshes import plate_with_hole


def assert_same(a, b, path: str = "geometry") -> None:
    """Every field equal, recursively: arrays to the bit (dtype, shape, values, NaN where NaN),
    shapely geometries by their WKB, dataclasses field by field (so a field added later is
    compared too)."""
    if dataclasses.is_dataclass(a):
        assert type(a) is type(b), path
        for f in dataclasses.fields(a):
            assert_same(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray), path
        assert (a.dtype, a.shape) == (b.dtype, b.shape), path
        np.testing.assert_array_equal(a, b, err_msg=path)
    elif isinstance(a, shapely.Geometry):
        assert isinstance(b, shapely.Geometry) and a.geom_type == b.geom_type, path
        assert shapely.to_wkb(a) == shapely.to_wkb(b), path
    elif isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), path
        for key in a:
            assert_same(a[key], b[key], f"{path}[{key!r}]")
    elif isinstance(a, (list, tuple)):
        assert type(a) is type(b) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, bool) or a is None or isinstance(a, str):
        assert a == b and type(a) is type(b), path
    elif isinstance(a, numbers.Integral):
        assert isinstance(b, numbers.Integral) and int(a) == int(b), path
    elif isinstance(a, numbers.Real):
        assert isinstance(b, numbers.Real) and float(a) == float(b), path
    else:
        raise AssertionError(f"{path}: no comparison for {type(a).__name__}")


@pytest.fixture(scope="module")
def door():
    v, f = load_mesh(example_part_stl_bytes(), "stl")
    return analyse_part(v, f)


@pytest.fixture(scope="module")
def plate_minus_z():
    v, f = plate_with_hole()
    return analyse_part(v, f, GeometryParams(grip_side="-z", pitch_mm=1.5, center_of_mass_mm=(1.0, -2.0, 0.0)))


def test_round_trip_keeps_every_field_of_the_example_part(door):
    again = PartGeometry.from_bytes(door.to_bytes())
    assert_same(door, again)
    assert np.isnan(door.view.height_mm).any()       # the uncovered pixels' NaN came back as NaN
    assert door.outline.geoms and door.hole_count == 5


def test_round_trip_of_a_minus_z_plate_with_extra(plate_minus_z):
    geometry = dataclasses.replace(plate_minus_z, extra={"note": "x", "values": [1, 2.5]})
    again = PartGeometry.from_bytes(geometry.to_bytes())
    assert_same(geometry, again)
    assert again.grip_side == "-z" and again.params.center_of_mass_mm == (1.0, -2.0, 0.0)


def test_decoded_geometry_computes_the_same_placement_grid(door):
    again = PartGeometry.from_bytes(door.to_bytes())
    ngoi = {name: 0.8 for name in SURFACE_CLASSES}
    a, b = placement_grid(door, 40.0, ngoi), placement_grid(again, 40.0, ngoi)
    np.testing.assert_array_equal(a.feasible, b.feasible)
    np.testing.assert_array_equal(a.surface_class, b.surface_class)
    assert a.feasible.any()
    assert door.summary() == again.summary()


def test_stored_bytes_are_plain_npz_of_about_the_rasters_size(door):
    blob = door.to_bytes()
    h, w = door.raster.shape
    # height 4 + normal 12 + exclusion 1 + distance 4 + gable 1 = 22 bytes a pixel, 8 a mass point
    payload = 22 * h * w + 8 * len(door.mass_points_xy_mm)
    assert payload < len(blob) < payload + 200_000
    with zipfile.ZipFile(io.BytesIO(blob)) as archive:
        meta = json.loads(np.load(archive.open("meta_json.npy"), allow_pickle=False).tobytes())
    assert meta["format"] == STORED_FORMAT
    assert meta["params"] == door.params.to_dict()


class _CreatesFileWhenUnpickled:
    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (open, (str(self.path), "w"))


def test_a_pickle_is_refused_and_never_run(tmp_path):
    marker = tmp_path / "unpickled"
    payload = pickle.dumps(_CreatesFileWhenUnpickled(marker))
    with pytest.raises(StoredGeometryError):
        PartGeometry.from_bytes(payload)
    assert not marker.exists()
    pickle.loads(payload).close()     # the payload does what it says when unpickled: the test can fail
    assert marker.exists()


def test_an_npz_with_an_object_array_is_refused(tmp_path, door):
    marker = tmp_path / "unpickled"
    with zipfile.ZipFile(io.BytesIO(door.to_bytes())) as archive:
        entries = {name[:-4]: np.load(archive.open(name), allow_pickle=False) for name in archive.namelist()}
    entries["extra_object"] = np.array([_CreatesFileWhenUnpickled(marker)], dtype=object)
    buffer = io.BytesIO()
    np.savez(buffer, **entries)
    with pytest.raises(StoredGeometryError):
        PartGeometry.from_bytes(buffer.getvalue())
    entries.pop("extra_object")
    entries["height_mm"] = np.array([_CreatesFileWhenUnpickled(marker)], dtype=object)
    buffer = io.BytesIO()
    np.savez(buffer, **entries)
    with pytest.raises(StoredGeometryError):
        PartGeometry.from_bytes(buffer.getvalue())
    assert not marker.exists()


@pytest.mark.parametrize("damage", ["truncated", "format", "shape", "garbage"])
def test_damaged_bytes_are_a_stored_geometry_error(door, damage):
    blob = door.to_bytes()
    if damage == "truncated":
        blob = blob[: len(blob) // 2]
    elif damage == "garbage":
        blob = b"\x00not an archive" * 10
    else:
        with zipfile.ZipFile(io.BytesIO(blob)) as archive:
            entries = {name[:-4]: np.load(archive.open(name), allow_pickle=False) for name in archive.namelist()}
        if damage == "format":
            meta = json.loads(entries["meta_json"].tobytes())
            meta["format"] = "gripdb.PartGeometry/0"
            entries["meta_json"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
        else:
            entries["height_mm"] = entries["height_mm"][:-1]
        buffer = io.BytesIO()
        np.savez(buffer, **entries)
        blob = buffer.getvalue()
    with pytest.raises(StoredGeometryError):
        PartGeometry.from_bytes(blob)
