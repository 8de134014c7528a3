"""Mesh in (docs/model.md §6.1): every kind of bad file raises the right error, good files load."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from gripdb.core.geometry import load_mesh, load_mesh_in_subprocess, sha256_hex, validate_mesh_arrays
from gripdb.core.geometry.mesh_io import MAX_PART_EXTENT_MM, MIN_PART_EXTENT_MM, face_areas
from gripdb.errors import InvalidInput, PayloadTooLarge, UnsupportedMediaType

from .meshes import binary_stl, plate_facts, plate_with_hole

DATA = Path(__file__).parent / "data"

TWO_TRIANGLES_OBJ = b"v 0 0 0\nv 10 0 0\nv 0 10 0\nv 10 10 0\nf 1 2 3\nf 2 4 3\n"
ASCII_STL = b"""solid t
facet normal 0 0 1
 outer loop
  vertex 0 0 0
  vertex 10 0 0
  vertex 0 10 0
 endloop
endfacet
facet normal 0 0 1
 outer loop
  vertex 10 0 0
  vertex 10 10 0
  vertex 0 10 0
 endloop
endfacet
endsolid t
"""
ASCII_PLY = b"""ply
format ascii 1.0
element vertex 4
property float x
property float y
property float z
element face 2
property list uchar int vertex_indices
end_header
0 0 0
10 0 0
0 10 0
10 10 0
3 0 1 2
3 1 3 2
"""


@pytest.fixture(scope="module")
def plate_stl() -> bytes:
    v, f = plate_with_hole()
    return binary_stl(v, f)


# ----------------------------------------------------------------------------------- good files
def test_binary_stl_loads_with_area_and_units(plate_stl):
    v, f = load_mesh(plate_stl, "stl", "mm")
    assert v.dtype == np.float64 and f.dtype == np.int64 and f.shape[1] == 3
    # float32 storage: area of the plate minus its (polygonal) hole to 1e-5
    assert face_areas(v, f).sum() == pytest.approx(plate_facts()["area"], rel=1e-4)
    v_in, _ = load_mesh(plate_stl, ".stl", "in")
    np.testing.assert_allclose(v_in, 25.4 * v)
    # in metres the plate would be hundreds of metres long (over MAX_PART_EXTENT_MM): a 10 mm
    # pair of triangles stands in, as 10 m
    v_mm, _ = load_mesh(ASCII_STL, "stl", "mm")
    v_m, _ = load_mesh(ASCII_STL, "STL", "m")
    np.testing.assert_allclose(v_m, 1000.0 * v_mm)


def test_part_extent_bounds(plate_stl):
    v, _ = load_mesh(plate_stl, "stl", "mm")
    side = float((v.max(axis=0) - v.min(axis=0)).max())
    with pytest.raises(InvalidInput) as exc:
        load_mesh(plate_stl, "stl", "m")                       # 1000 × side mm > 100 m
    assert exc.value.errors[0]["value"] == pytest.approx(1000.0 * side)
    assert exc.value.errors[0]["limit"] == {"ge": MIN_PART_EXTENT_MM, "le": MAX_PART_EXTENT_MM}
    tiny = ASCII_STL.replace(b"10 ", b"0.0001 ")                # 0.1 µm-sized triangles
    assert tiny != ASCII_STL
    with pytest.raises(InvalidInput, match="largest side"):
        load_mesh(tiny, "stl", "mm")


@pytest.mark.parametrize("data, ft", [(ASCII_STL, "stl"), (TWO_TRIANGLES_OBJ, "obj"), (ASCII_PLY, "ply")])
def test_text_formats_load(data, ft):
    v, f = load_mesh(data, ft, "mm")
    assert len(f) == 2
    assert face_areas(v, f).sum() == pytest.approx(100.0)


def test_binary_stl_starting_with_solid_is_read_as_binary():
    v, f = plate_with_hole()
    data = binary_stl(v, f, header=b"solid but binary")
    _, faces = load_mesh(data, "stl")
    assert len(faces) == len(f)


def test_obj_with_latin1_comment_loads():
    data = b"# pi\xe8ce d\xe9mo\n" + TWO_TRIANGLES_OBJ
    _, f = load_mesh(data, "obj")
    assert len(f) == 2


def test_step_plate_loads_in_its_own_units():
    """A hand-written AP214 STEP of one planar 100 × 50 mm face (file unit mm): the caller's unit
    is ignored because the file declares its own."""
    data = (DATA / "plate_100x50.step").read_bytes()
    for units in ("mm", "in"):
        v, f = load_mesh(data, "step", units)
        assert face_areas(v, f).sum() == pytest.approx(5000.0, rel=1e-6)
        np.testing.assert_allclose(v.max(axis=0), [100.0, 50.0, 0.0], atol=1e-4)
    _, f = load_mesh(data, "stp")
    assert len(f) >= 2


def test_sha256_hex():
    assert sha256_hex(b"") == "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"


# ------------------------------------------------------------------------------------ bad files
def test_unsupported_type_is_unsupported_media_type():
    with pytest.raises(UnsupportedMediaType) as e:
        load_mesh(b"0 0 0", "xyz")
    assert e.value.errors[0]["field"] == "file_type"


def test_bad_units_are_422():
    with pytest.raises(InvalidInput) as e:
        load_mesh(TWO_TRIANGLES_OBJ, "obj", "furlong")
    assert e.value.errors[0]["field"] == "units"


@pytest.mark.parametrize("ft", ["stl", "obj", "ply", "step"])
def test_empty_file(ft):
    with pytest.raises(InvalidInput, match="empty"):
        load_mesh(b"", ft)


@pytest.mark.parametrize("ft", ["stl", "obj", "ply"])
def test_random_bytes(ft):
    rng = np.random.default_rng(3)
    data = rng.bytes(5000)
    with pytest.raises(InvalidInput) as e:
        load_mesh(data, ft)
    assert e.value.errors[0]["field"] == "file"


def test_random_bytes_as_step(capfd):
    with pytest.raises(InvalidInput):
        load_mesh(os.urandom(2000), "step")
    capfd.readouterr()  # OpenCASCADE prints its complaint to stdout


def test_stl_header_lying_about_count(plate_stl):
    n = int.from_bytes(plate_stl[80:84], "little")
    lying = plate_stl[:80] + (n + 7).to_bytes(4, "little") + plate_stl[84:]
    with pytest.raises(InvalidInput, match="declares") as e:
        load_mesh(lying, "stl")
    assert e.value.errors[0]["limit"] == 84 + 50 * (n + 7)
    truncated = plate_stl[:-50 * 3]
    with pytest.raises(InvalidInput, match="declares"):
        load_mesh(truncated, "stl")


def test_nan_vertices_binary_stl_and_obj():
    v, f = plate_with_hole()
    v = v.copy()
    v[5, 1] = np.nan
    v[17, 2] = np.inf
    with pytest.raises(InvalidInput, match="non-finite") as e:
        load_mesh(binary_stl(v, f), "stl")
    assert e.value.errors[0]["value"] >= 2
    with pytest.raises(InvalidInput, match="non-finite"):
        load_mesh(b"v 0 0 0\nv nan 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 1 3 4\n", "obj")


def test_zero_area_faces_only():
    collinear = b"v 0 0 0\nv 1 1 1\nv 2 2 2\nv 3 3 3\nf 1 2 3\nf 2 3 4\nf 1 1 2\n"
    with pytest.raises(InvalidInput, match="zero area"):
        load_mesh(collinear, "obj")


def test_single_triangle():
    with pytest.raises(InvalidInput, match="single") as e:
        load_mesh(b"v 0 0 0\nv 10 0 0\nv 0 10 0\nf 1 2 3\n", "obj")
    assert e.value.errors[0]["problem"] == "single triangle"
    # one good triangle plus degenerate ones is still a single triangle
    with pytest.raises(InvalidInput, match="single"):
        load_mesh(b"v 0 0 0\nv 10 0 0\nv 0 10 0\nv 20 0 0\nf 1 2 3\nf 1 2 4\n", "obj")


def test_bad_obj_index():
    with pytest.raises(InvalidInput):
        load_mesh(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\nf 1 2 3\n", "obj")


def test_over_face_limit_is_413_before_parsing(plate_stl):
    n = int.from_bytes(plate_stl[80:84], "little")
    with pytest.raises(PayloadTooLarge) as e:
        load_mesh(plate_stl, "stl", max_faces=n - 1)
    assert e.value.errors[0] == {"field": "faces", "value": n, "limit": n - 1}
    with pytest.raises(PayloadTooLarge):
        load_mesh(ASCII_STL, "stl", max_faces=1)
    with pytest.raises(PayloadTooLarge):
        load_mesh(ASCII_PLY, "ply", max_faces=1)
    with pytest.raises(PayloadTooLarge):
        load_mesh(TWO_TRIANGLES_OBJ, "obj", max_faces=1)
    # a PLY header declaring a huge face count is rejected without reading the body
    huge = ASCII_PLY.replace(b"element face 2", b"element face 999999999")
    with pytest.raises(PayloadTooLarge):
        load_mesh(huge, "ply", max_faces=1000)


def test_validate_arrays_names_the_fault():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    f = np.array([[0, 1, 2], [1, 3, 2]])
    validate_mesh_arrays(v, f)
    with pytest.raises(InvalidInput, match="out of range"):
        validate_mesh_arrays(v, np.array([[0, 1, 2], [1, 3, 4]]))
    with pytest.raises(InvalidInput, match="no triangles"):
        validate_mesh_arrays(v, np.zeros((0, 3), int))
    with pytest.raises(InvalidInput, match="shape"):
        validate_mesh_arrays(v[:, :2], f)
    with pytest.raises(InvalidInput, match="integers"):
        validate_mesh_arrays(v, f.astype(float))


# ---------------------------------------------------------------------------------- subprocess
def test_subprocess_parse_returns_arrays_and_errors(plate_stl):
    v, f = load_mesh_in_subprocess(plate_stl, "stl", "in", 100_000)
    v_local, f_local = load_mesh(plate_stl, "stl", "in", 100_000)
    np.testing.assert_array_equal(v, v_local)
    np.testing.assert_array_equal(f, f_local)
    n = int.from_bytes(plate_stl[80:84], "little")
    with pytest.raises(PayloadTooLarge):
        load_mesh_in_subprocess(plate_stl, "stl", "mm", n - 1)
    with pytest.raises(InvalidInput, match="single"):
        load_mesh_in_subprocess(b"v 0 0 0\nv 10 0 0\nv 0 10 0\nf 1 2 3\n", "obj")
    with pytest.raises(UnsupportedMediaType):
        load_mesh_in_subprocess(b"x", "dxf")


@pytest.mark.slow
def test_subprocess_memory_cap_turns_a_big_parse_into_413():
    """2 M triangles (100 MB) need ≈ 0.6 GB on top of the child's ≈ 0.5 GB baseline: refused
    under a 0.8 GB address-space cap, parsed under 3 GB."""
    n = 2_000_000
    rng = np.random.default_rng(0)
    rec = np.zeros(n, dtype=[("n", "<f4", (3,)), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["v"] = rng.random((n, 3, 3), dtype=np.float32) * 100
    data = b" " * 80 + np.uint32(n).tobytes() + rec.tobytes()
    del rec
    with pytest.raises(PayloadTooLarge, match="memory"):
        load_mesh_in_subprocess(data, "stl", "mm", 4_000_000, memory_limit_bytes=800 * 2**20)
    _, f = load_mesh_in_subprocess(data, "stl", "mm", 4_000_000, memory_limit_bytes=3 * 2**30)
    assert len(f) == n
