"""A corpus of hostile mesh files (issue 18: kept as a test after an adversarial session refused all
of them by hand): each upload is a 413, 415 or 422 problem document, on SQLite and PostgreSQL, and
nothing is stored. Built from bytes here, so the corpus is its own documentation."""

from __future__ import annotations

import gzip
import struct

import numpy as np
import pytest

from service.problems import Problem
from tests.api.test_parts_api import PROBLEM, upload
from tests.meshes import plate, stl_bytes

TRIANGLE = ((0.0, 0.0, 0.0), (10.0, 0.0, 0.0), (0.0, 10.0, 0.0))


def binary_stl(triangles, count: int | None = None, header: bytes = b"hostile".ljust(80, b" ")) -> bytes:
    """A binary STL of ``triangles`` (each three (x, y, z)) whose header declares ``count`` of them."""
    body = b"".join(struct.pack("<12fH", 0.0, 0.0, 1.0, *(c for v in tri for c in v), 0) for tri in triangles)
    return header + struct.pack("<I", len(triangles) if count is None else count) + body


def two(tri=TRIANGLE, shift=20.0):
    """Two copies of one triangle, the second moved by ``shift`` mm in x."""
    return [tri, tuple((x + shift, y, z) for x, y, z in tri)]


def ply_ascii(vertices: str, faces: str, n_vertices: int, n_faces: int) -> bytes:
    return (f"ply\nformat ascii 1.0\nelement vertex {n_vertices}\nproperty float x\nproperty float y\n"
            f"property float z\nelement face {n_faces}\nproperty list uchar int vertex_indices\nend_header\n"
            f"{vertices}{faces}").encode()


RANDOM = np.random.default_rng(18).bytes(4096)
NAN = float("nan")

CORPUS = {
    "empty": (b"", "part.stl"),
    "one byte": (b"\x00", "part.stl"),
    "header only": (b"h" * 80, "part.stl"),
    "no triangles": (binary_stl([]), "part.stl"),
    "count lies high": (binary_stl(two(), count=10_000_000), "part.stl"),
    "count lies, truncated": (binary_stl(two(), count=3)[:-30], "part.stl"),
    "NaN vertices": (binary_stl([((NAN, 0, 0), (1, NAN, 0), (0, 1, NAN))] * 4), "part.stl"),
    "infinite vertices": (binary_stl([((float("inf"), 0, 0), (1, 0, 0), (0, 1, 0))] * 4), "part.stl"),
    "float32 maximum extent": (binary_stl(two(((0, 0, 0), (3.4e38, 0, 0), (0, 3.4e38, 0)))), "part.stl"),
    "only zero-area faces": (binary_stl([((0, 0, 0), (1, 1, 1), (2, 2, 2))] * 10), "part.stl"),
    "a single triangle": (binary_stl([TRIANGLE]), "part.stl"),
    "a micrometre part": (binary_stl(two(tuple(tuple(c * 1e-5 for c in v) for v in TRIANGLE), 1e-5)), "part.stl"),
    "ASCII STL without facets": (b"solid x\nendsolid x\n", "part.stl"),
    "ASCII STL, words for numbers": (b"solid x\nfacet normal 0 0 1\nouter loop\nvertex a b c\nvertex 1 0 0\n"
                                     b"vertex 0 1 0\nendloop\nendfacet\nendsolid x\n", "part.stl"),
    "ASCII STL cut mid-facet": (b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1", "part.stl"),
    "random bytes as STL": (RANDOM, "part.stl"),
    "random bytes as PLY": (RANDOM, "part.ply"),
    "random bytes as OBJ": (RANDOM, "part.obj"),
    "random bytes as STEP": (RANDOM, "part.step"),
    "NUL bytes": (b"\x00" * 10_000, "part.stl"),
    "gzip-compressed STL": (gzip.compress(stl_bytes(plate(100, 80))), "part.stl"),
    "OBJ index past the end": (b"v 0 0 0\nv 10 0 0\nv 0 10 0\nf 1 2 3\nf 1 2 99\n", "part.obj"),
    "OBJ index 0": (b"v 0 0 0\nv 10 0 0\nv 0 10 0\nv 10 10 0\nf 0 1 2\nf 1 2 3\n", "part.obj"),
    "OBJ vertices, no faces": (b"v 0 0 0\nv 10 0 0\nv 0 10 0\n", "part.obj"),
    "OBJ NaN vertex": (b"v nan 0 0\nv 10 0 0\nv 0 10 0\nv 10 10 0\nf 1 2 3\nf 2 3 4\n", "part.obj"),
    "OBJ in UTF-16": ("v 0 0 0\nv 10 0 0\nv 0 10 0\nv 10 10 0\nf 1 2 3\nf 2 4 3\n".encode("utf-16"), "part.obj"),
    "PLY header claims a billion vertices": (ply_ascii("0 0 0\n1 0 0\n0 1 0\n", "3 0 1 2\n", 10**9, 1), "part.ply"),
    "PLY face past the vertices": (ply_ascii("0 0 0\n10 0 0\n0 10 0\n10 10 0\n", "3 0 1 2\n3 1 2 77\n", 4, 2),
                                   "part.ply"),
    "PLY binary, body cut": (b"ply\nformat binary_little_endian 1.0\nelement vertex 100\nproperty float x\n"
                             b"property float y\nproperty float z\nend_header\n" + b"\x00" * 12, "part.ply"),
    "STEP without a shape": (b"ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\nENDSEC;\nEND-ISO-10303-21;\n", "part.step"),
    "a Word file": (b"PK\x03\x04 not a mesh", "part.docx"),
    "an executable": (b"\x7fELF\x02\x01\x01" + b"\x00" * 100, "part.exe"),
}


@pytest.mark.parametrize("name", list(CORPUS))
def test_a_hostile_mesh_is_a_problem_and_stores_nothing(client, name):
    data, filename = CORPUS[name]
    resp = upload(client, data, filename=filename)
    assert resp.status_code in (413, 415, 422), (name, resp.status_code, resp.text)
    assert resp.headers["content-type"].startswith(PROBLEM)
    body = Problem.model_validate(resp.json())
    assert body.errors and all(e.field for e in body.errors), resp.text
    assert client.get("/v1/parts").json()["total"] == 0
