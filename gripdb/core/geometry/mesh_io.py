"""Mesh in (docs/model.md §6.1): bytes of an upload -> validated triangle arrays in mm.

trimesh fails silently on bad files (docs/engineering.md): a lying binary-STL header or random
bytes load as an empty scene, bad OBJ indices raise ``IndexError``, random bytes as PLY raise
``UnicodeDecodeError``. So: the file type is whitelisted, binary STL (the common, and the
large, case) is parsed here with ``numpy.frombuffer`` after checking its declared triangle
count against the byte length, cheap counts are checked against ``max_faces`` before any
parse, every trimesh failure is caught, and the arrays that come out are checked
(non-empty, finite, indices in range, not all zero-area, more than one triangle).

Memory: the binary-STL path costs ≈ 2.3× the file size (float32 view → float64 copy); trimesh
costs ≈ 12× the file size. :func:`load_mesh_in_subprocess` runs the parse in a child
process under an ``RLIMIT_AS`` cap so a hostile file cannot take the API process down.
"""

from __future__ import annotations

import hashlib
import io
import multiprocessing
import re
import sys
from typing import Any

import numpy as np
import numpy.typing as npt

from gripdb.core.errors import GripdbError, InvalidInput, PayloadTooLarge, UnsupportedMediaType

#: file types accepted (``stp`` is an alias of ``step``)
SUPPORTED_FILE_TYPES: tuple[str, ...] = ("stl", "ply", "obj", "step", "stp")
#: length units accepted and their factor to mm
UNIT_TO_MM: dict[str, float] = {"mm": 1.0, "m": 1000.0, "in": 25.4}
#: Bounds on a part's largest bounding-box side, mm. Nothing a suction gripper handles is
#: smaller than 0.1 mm (an 0201 component is 0.6 mm long; the smallest cup in the data tables is
#: 0.1 mm) or larger than 100 m (a wind-turbine blade); a file outside them is in other units
#: than declared, or has stray geometry (two triangles 1e12 mm apart were accepted, and their
#: "part" segmented at ±5e11 mm).
MIN_PART_EXTENT_MM = 0.1
MAX_PART_EXTENT_MM = 100_000.0

_STL_HEADER_BYTES = 80
_STL_RECORD = np.dtype([("normal", "<f4", (3,)), ("v", "<f4", (3, 3)), ("attr", "<u2")])  # 50 bytes


def sha256_hex(data: bytes) -> str:
    """Hex SHA-256 of ``data`` (content address of an uploaded mesh)."""
    return hashlib.sha256(data).hexdigest()


def normalise_file_type(file_type: str) -> str:
    """Lower-case, strip a leading dot, map ``stp`` to ``step``; 415 when not supported."""
    ft = str(file_type or "").strip().lower().lstrip(".")
    if ft not in SUPPORTED_FILE_TYPES:
        raise UnsupportedMediaType(
            f"mesh file type {file_type!r} is not supported; use one of {list(SUPPORTED_FILE_TYPES)}",
            errors=[{"field": "file_type", "value": str(file_type), "problem": "unsupported"}])
    return "step" if ft == "stp" else ft


def load_mesh(data: bytes, file_type: str, units: str = "mm", max_faces: int = 4_000_000
              ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """Parse and validate a mesh file (docs/model.md §6.1).

    Parameters
    ----------
    data : bytes           the file's content
    file_type : str        ``stl`` (binary or ASCII), ``ply``, ``obj``, ``step``/``stp``
    units : str            the caller's length unit: ``mm``, ``m`` or ``in`` (STEP files declare
                           their own unit, which wins: OpenCASCADE converts it)
    max_faces : int        triangle limit (413 above it; checked before parsing where the file
                           declares its size)

    Returns
    -------
    vertices : (V, 3) float64, mm
    faces : (F, 3) int64, indices into ``vertices``; F >= 2, not every face has zero area

    Raises
    ------
    UnsupportedMediaType   file type not in :data:`SUPPORTED_FILE_TYPES`
    PayloadTooLarge        more than ``max_faces`` triangles
    InvalidInput           empty, unparseable, lying header, non-finite coordinates, indices out
                           of range, only zero-area faces, a single triangle, bad ``units``, a
                           largest side outside [MIN_PART_EXTENT_MM, MAX_PART_EXTENT_MM]
    """
    ft = normalise_file_type(file_type)
    scale = _unit_scale(units)
    if not isinstance(max_faces, int) or max_faces < 1:
        raise InvalidInput("max_faces must be a positive integer",
                           errors=[{"field": "max_faces", "value": repr(max_faces), "problem": "must be >= 1"}])
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise InvalidInput("mesh data must be bytes", errors=[{"field": "file", "value": type(data).__name__,
                                                              "problem": "not bytes"}])
    data = bytes(data)
    if len(data) == 0:
        raise InvalidInput("the mesh file is empty", errors=[{"field": "file", "value": 0, "problem": "empty file"}])

    if ft == "stl" and _is_binary_stl_candidate(data):
        vertices, faces = _parse_binary_stl(data, max_faces)
    else:
        _precheck_text_counts(data, ft, max_faces)
        vertices, faces, file_scale = _parse_with_trimesh(data, ft)
        if ft == "step":  # a STEP file declares its unit; cascadio hands over metres
            scale = file_scale
    vertices = vertices * scale if scale != 1.0 else vertices
    _, extent_mm = checked_face_areas(vertices, faces, max_faces=max_faces)
    if not MIN_PART_EXTENT_MM <= extent_mm <= MAX_PART_EXTENT_MM:
        declared = "in the STEP file's own unit" if ft == "step" else f"in units {units!r}"
        raise InvalidInput(
            f"the part's largest side is {extent_mm:.4g} mm {declared}, outside "
            f"{MIN_PART_EXTENT_MM:g}–{MAX_PART_EXTENT_MM:g} mm: check the units, or remove stray geometry",
            errors=[{"field": "file", "value": extent_mm, "problem": "part extent out of range (mm)",
                     "limit": {"ge": MIN_PART_EXTENT_MM, "le": MAX_PART_EXTENT_MM}}])
    return vertices, faces


def validate_mesh_arrays(vertices: npt.ArrayLike, faces: npt.ArrayLike, *, max_faces: int | None = None) -> None:
    """Check mesh arrays; raise :class:`InvalidInput` / :class:`PayloadTooLarge` naming the fault.

    vertices (V, 3) finite floats; faces (F, 3) integers in [0, V); F <= max_faces; at least two
    faces of non-zero area; the non-degenerate faces span an area (not all collinear).
    """
    checked_face_areas(vertices, faces, max_faces=max_faces)


def checked_face_areas(vertices: npt.ArrayLike, faces: npt.ArrayLike, *, max_faces: int | None = None
                       ) -> tuple[npt.NDArray[np.float64], float]:
    """:func:`validate_mesh_arrays`, returning what it computed on the way:
    (face areas (F,) float64, extent = largest bounding-box side, mm)."""
    vertices = np.asarray(vertices)
    faces = np.asarray(faces)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or vertices.shape[0] == 0:
        raise InvalidInput("the mesh has no vertices" if vertices.size == 0 else
                           f"vertices must have shape (V, 3), got {vertices.shape}",
                           errors=[{"field": "vertices", "value": list(vertices.shape), "problem": "no vertices"
                                    if vertices.size == 0 else "shape must be (V, 3)"}])
    if faces.ndim != 2 or faces.shape[1] != 3 or faces.shape[0] == 0:
        raise InvalidInput("the mesh has no triangles" if faces.size == 0 else
                           f"faces must have shape (F, 3), got {faces.shape}",
                           errors=[{"field": "faces", "value": list(faces.shape), "problem": "no triangles"
                                    if faces.size == 0 else "shape must be (F, 3)"}])
    n_faces = int(faces.shape[0])
    if max_faces is not None and n_faces > max_faces:
        raise PayloadTooLarge(f"the mesh has {n_faces} triangles, the limit is {max_faces}",
                              errors=[{"field": "faces", "value": n_faces, "limit": max_faces}])
    if not np.issubdtype(faces.dtype, np.integer):
        raise InvalidInput("face indices must be integers",
                           errors=[{"field": "faces", "value": str(faces.dtype), "problem": "not integer"}])
    if not np.issubdtype(vertices.dtype, np.number):
        raise InvalidInput("vertex coordinates must be numbers",
                           errors=[{"field": "vertices", "value": str(vertices.dtype), "problem": "not numeric"}])
    if not np.isfinite(vertices).all():
        bad = int((~np.isfinite(vertices).all(axis=1)).sum())
        raise InvalidInput(f"{bad} of {vertices.shape[0]} vertices have non-finite coordinates (NaN or Inf)",
                           errors=[{"field": "vertices", "value": bad, "problem": "non-finite coordinates"}])
    fmin, fmax = int(faces.min()), int(faces.max())
    if fmin < 0 or fmax >= vertices.shape[0]:
        raise InvalidInput(f"face indices out of range: must lie in [0, {vertices.shape[0] - 1}], "
                           f"found [{fmin}, {fmax}]",
                           errors=[{"field": "faces", "value": [fmin, fmax], "limit": vertices.shape[0] - 1,
                                    "problem": "index out of range"}])
    areas = face_areas(vertices, faces)
    extent = float((vertices.max(axis=0) - vertices.min(axis=0)).max())
    # a face counts as degenerate below (1e-12 · extent)² area: float noise of a collinear triple
    good = areas > degenerate_area_limit(extent)
    n_good = int(good.sum())
    if n_good == 0:
        raise InvalidInput(f"all {n_faces} triangles have zero area (degenerate or collinear vertices)",
                           errors=[{"field": "faces", "value": n_faces, "problem": "all faces have zero area"}])
    if n_good == 1:
        raise InvalidInput("the mesh has a single non-degenerate triangle; a part needs a surface of several",
                           errors=[{"field": "faces", "value": 1, "problem": "single triangle", "limit": 2}])
    return areas, extent


def degenerate_area_limit(extent_mm: float) -> float:
    """Area below which a face is degenerate: (1e-12 · extent)², the float noise of a collinear triple."""
    return (1e-12 * max(float(extent_mm), 1e-300)) ** 2


def face_areas(vertices: npt.ArrayLike, faces: npt.NDArray[np.integer[Any]]) -> npt.NDArray[np.float64]:
    """(F,) float64 triangle areas (units of ``vertices`` squared)."""
    v = np.asarray(vertices, dtype=np.float64)
    a = v[faces[:, 0]]
    ab = v[faces[:, 1]] - a
    ac = v[faces[:, 2]] - a
    del a
    # the cross product by components: np.cross copies its inputs
    cx = ab[:, 1] * ac[:, 2] - ab[:, 2] * ac[:, 1]
    cy = ab[:, 2] * ac[:, 0] - ab[:, 0] * ac[:, 2]
    cz = ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0]
    areas: npt.NDArray[np.float64] = 0.5 * np.sqrt(cx * cx + cy * cy + cz * cz)
    return areas


# ---------------------------------------------------------------------------------- parsers
def _unit_scale(units: str) -> float:
    if units not in UNIT_TO_MM:
        raise InvalidInput(f"units must be one of {list(UNIT_TO_MM)}, got {units!r}",
                           errors=[{"field": "units", "value": str(units), "problem": "unknown unit"}])
    return UNIT_TO_MM[units]


def _is_binary_stl_candidate(data: bytes) -> bool:
    """Binary unless it looks like ASCII STL (starts with ``solid`` and has ``facet``) and the
    binary size formula does not hold (some binary exporters also start with ``solid``)."""
    if len(data) >= 84:
        n = int.from_bytes(data[80:84], "little")
        if 84 + 50 * n == len(data):
            return True
    head = data[:1024].lstrip().lower()
    return not (head.startswith(b"solid") and (b"facet" in data[:4096].lower() or len(data) < 84))


def _parse_binary_stl(data: bytes, max_faces: int) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    if len(data) < 84:
        raise InvalidInput(f"binary STL needs at least 84 bytes, the file has {len(data)}",
                           errors=[{"field": "file", "value": len(data), "limit": 84, "problem": "truncated STL"}])
    n = int.from_bytes(data[80:84], "little")
    need = 84 + 50 * n
    # the size check first: random bytes declare a random (often huge) count, and a header
    # that contradicts the file is a malformed file (422), not a large one
    if need != len(data):
        raise InvalidInput(
            f"binary STL header declares {n} triangles ({need} bytes) but the file has {len(data)} bytes",
            errors=[{"field": "file", "value": len(data), "limit": need,
                     "problem": "STL triangle count does not match the file size"}])
    if n > max_faces:
        raise PayloadTooLarge(f"the STL declares {n} triangles, the limit is {max_faces}",
                              errors=[{"field": "faces", "value": n, "limit": max_faces}])
    if n == 0:
        raise InvalidInput("the STL file has no triangles",
                           errors=[{"field": "faces", "value": 0, "problem": "no triangles"}])
    records = np.frombuffer(data, dtype=_STL_RECORD, count=n, offset=84)
    # (n, 3, 3) float32 view -> one float64 (3n, 3) copy; faces are 0..3n-1 (a triangle soup,
    # vertices are not merged: nothing downstream needs connectivity)
    vertices = records["v"].reshape(-1, 3).astype(np.float64)
    faces = np.arange(3 * n, dtype=np.int64).reshape(n, 3)
    return vertices, faces


_PLY_FACE = re.compile(rb"element\s+face\s+(\d+)")
_PLY_VERTEX = re.compile(rb"element\s+vertex\s+(\d+)")


def _precheck_text_counts(data: bytes, ft: str, max_faces: int) -> None:
    """Cheap counts before a parse: declared/obvious triangle counts vs ``max_faces``."""
    declared: int | None = None
    if ft == "stl":  # ASCII STL: one 'endloop' per triangle
        declared = data.count(b"endloop") + data.count(b"ENDLOOP")
    elif ft == "obj":  # lower bound: polygons with more corners become several triangles
        declared = data.count(b"\nf ") + (1 if data.startswith(b"f ") else 0)
    elif ft == "ply":
        end = data.find(b"end_header")
        header = data[: end if end >= 0 else 4096]
        m = _PLY_FACE.search(header)
        declared = int(m.group(1)) if m else None
        mv = _PLY_VERTEX.search(header)
        if mv and int(mv.group(1)) > 3 * max_faces + 3:
            raise PayloadTooLarge(f"the PLY declares {int(mv.group(1))} vertices, more than a "
                                  f"{max_faces}-triangle mesh can use",
                                  errors=[{"field": "vertices", "value": int(mv.group(1)), "limit": 3 * max_faces}])
    if declared is not None and declared > max_faces:
        raise PayloadTooLarge(f"the {ft.upper()} file holds at least {declared} triangles, the limit is {max_faces}",
                              errors=[{"field": "faces", "value": declared, "limit": max_faces}])


def _parse_with_trimesh(data: bytes, ft: str) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64], float]:
    """(vertices, faces, factor from the file's own declared unit to mm, 1.0 if none)."""
    import trimesh  # heavy; imported where used

    if ft == "step":
        try:
            import cascadio  # noqa: F401  (trimesh's STEP loader)
        except ImportError as exc:  # pragma: no cover - cascadio is a dependency
            raise UnsupportedMediaType("STEP needs the 'cascadio' package, which is not installed",
                                       errors=[{"field": "file_type", "value": "step",
                                                "problem": "cascadio missing"}]) from exc
    if ft in ("obj", "stl"):
        data = _as_utf8(data)
    try:
        loaded = trimesh.load(io.BytesIO(data), file_type=ft, process=False)
    except MemoryError:
        raise
    except Exception as exc:  # trimesh raises anything: IndexError, UnicodeDecodeError, KeyError...
        raise InvalidInput(f"the file could not be read as {ft.upper()} ({type(exc).__name__})",
                           errors=[{"field": "file", "value": ft, "problem": f"unparseable: {type(exc).__name__}"}]
                           ) from exc
    meshes = _collect_triangle_meshes(loaded)
    if not meshes:
        raise InvalidInput(f"the {ft.upper()} file holds no triangles (empty or unreadable content)",
                           errors=[{"field": "file", "value": ft, "problem": "no triangles"}])
    if len(meshes) == 1:
        vertices, faces = meshes[0]
    else:
        offsets = np.cumsum([0] + [len(v) for v, _ in meshes[:-1]])
        vertices = np.concatenate([v for v, _ in meshes])
        faces = np.concatenate([f + o for (_, f), o in zip(meshes, offsets)])
    file_scale = 1.0
    file_units = getattr(loaded, "units", None)
    if file_units:
        try:
            file_scale = float(trimesh.units.unit_conversion(file_units, "millimeters"))
        except Exception:  # an unknown unit name: leave the numbers alone
            file_scale = 1.0
    return np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64), file_scale


def _as_utf8(data: bytes) -> bytes:
    """Text formats: valid UTF-8 passes; anything else is read as Latin-1 (every byte is a
    character) and re-encoded, so trimesh never reaches for an encoding detector."""
    try:
        data.decode("utf-8")
        return data
    except UnicodeDecodeError:
        return data.decode("latin-1").encode("utf-8")


def _collect_triangle_meshes(loaded: Any) -> list[tuple[npt.NDArray[Any], npt.NDArray[Any]]]:
    """Triangle arrays of a trimesh load result (Trimesh or Scene, with scene transforms)."""
    import trimesh

    out: list[tuple[npt.NDArray[Any], npt.NDArray[Any]]] = []
    if isinstance(loaded, trimesh.Trimesh):
        if len(loaded.faces):
            out.append((np.asarray(loaded.vertices), np.asarray(loaded.faces)))
    elif isinstance(loaded, trimesh.Scene):
        try:
            dumped = loaded.dump(concatenate=False)
        except Exception:  # a scene graph trimesh cannot flatten
            dumped = list(loaded.geometry.values())
        for geom in dumped:
            if isinstance(geom, trimesh.Trimesh) and len(geom.faces):
                out.append((np.asarray(geom.vertices), np.asarray(geom.faces)))
    return out


# ------------------------------------------------------------------------- subprocess parse
def _child_parse(conn: Any, data: bytes, file_type: str, units: str, max_faces: int,
                 memory_limit_bytes: int | None) -> None:
    """Child process body: cap the address space, parse, send arrays or the error back."""
    try:
        if memory_limit_bytes:
            import resource

            soft, hard = resource.getrlimit(resource.RLIMIT_AS)
            limit = memory_limit_bytes if hard == resource.RLIM_INFINITY else min(memory_limit_bytes, hard)
            resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
        vertices, faces = load_mesh(data, file_type, units, max_faces)
        conn.send(("ok", vertices, faces))
    except GripdbError as exc:
        conn.send(("error", type(exc).__name__, exc.detail, exc.errors))
    except MemoryError:
        conn.send(("memory", None, None))
    except BaseException as exc:  # anything else is a file we cannot read
        conn.send(("error", "InvalidInput", f"the file could not be read ({type(exc).__name__})",
                   [{"field": "file", "value": file_type, "problem": f"unparseable: {type(exc).__name__}"}]))
    finally:
        conn.close()


_ERROR_TYPES = {"InvalidInput": InvalidInput, "PayloadTooLarge": PayloadTooLarge,
                "UnsupportedMediaType": UnsupportedMediaType}


def load_mesh_in_subprocess(data: bytes, file_type: str, units: str = "mm", max_faces: int = 4_000_000, *,
                            memory_limit_bytes: int | None = 3 * 2**30, timeout_s: float = 120.0,
                            start_method: str = "forkserver") -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """:func:`load_mesh` in a child process with an ``RLIMIT_AS`` cap (Linux/macOS).

    Same arguments, result and errors as :func:`load_mesh`, plus:

    memory_limit_bytes   address-space cap of the child (None = no cap); exceeding it gives
                         :class:`PayloadTooLarge`.
    timeout_s            wall-clock limit; exceeding it kills the child and gives
                         :class:`PayloadTooLarge` (the file is too big or too complex).
    start_method         ``forkserver`` (default, safe in a threaded server) or ``spawn``; never
                         ``fork`` from a threaded process.

    Cheap checks (type, units, empty) run in the caller first, so the common rejections cost
    no process start.
    """
    normalise_file_type(file_type)
    _unit_scale(units)
    if len(data) == 0:
        raise InvalidInput("the mesh file is empty", errors=[{"field": "file", "value": 0, "problem": "empty file"}])
    ctx = multiprocessing.get_context(start_method)
    if start_method == "forkserver":
        # The fork server imports this module (numpy) and the program's main module (which every
        # child runs again as ``__mp_main__``, and whose imports are then already there) once,
        # when it starts; each parse is then a fork of it (tens of ms) instead of an interpreter
        # importing them (1.5–3 s a file on a loaded 2-core machine). The child still runs alone
        # under its own RLIMIT_AS.
        main_spec = getattr(sys.modules.get("__main__"), "__spec__", None)
        ctx.set_forkserver_preload(["__main__", *([main_spec.name] if main_spec else []), __name__])
    parent, child = ctx.Pipe(duplex=False)
    # typeshed types get_context(str) as BaseContext, which lacks Process; every concrete context it
    # returns (fork, forkserver, spawn) has it
    proc = ctx.Process(  # type: ignore[attr-defined]
        target=_child_parse, args=(child, bytes(data), file_type, units, max_faces, memory_limit_bytes), daemon=True)
    proc.start()
    child.close()
    try:
        if not parent.poll(timeout_s):
            raise PayloadTooLarge(f"parsing the mesh took longer than {timeout_s:g} s",
                                  errors=[{"field": "file", "value": len(data), "problem": "parse time limit",
                                           "limit": timeout_s}])
        try:
            message = parent.recv()
        except EOFError:  # the child died without a word (killed, crashed in C code)
            proc.join(5)
            raise InvalidInput(f"the mesh parser process died (exit code {proc.exitcode})",
                               errors=[{"field": "file", "value": file_type, "problem": "parser crashed"}]) from None
    finally:
        parent.close()
        if proc.is_alive():
            proc.kill()
        proc.join(5)
    kind = message[0]
    if kind == "ok":
        return message[1], message[2]
    if kind == "memory":
        raise PayloadTooLarge(
            f"parsing the mesh needs more than the {memory_limit_bytes / 2**30:.1f} GiB memory limit"
            if memory_limit_bytes else "parsing the mesh ran out of memory",
            errors=[{"field": "file", "value": len(data), "limit": memory_limit_bytes, "problem": "memory limit"}])
    _, name, detail, errors = message
    raise _ERROR_TYPES.get(name, InvalidInput)(detail, errors=errors)
