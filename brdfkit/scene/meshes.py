"""Triangle meshes in world space: OBJ/PLY readers, generated shapes and vertex normals.

:func:`build_mesh` places a shape's local triangles in world space (after ``to_world``) as a
:class:`Mesh` with vertices, normals and face normals;
:func:`brdfkit.scene.shapes.triangulate`, which both renderers read shapes through, calls it with
the triangles of the shape's registry entry, so the local render and the Mitsuba reference see the
same triangles.

Vertex normals come from the file (OBJ ``vn``, PLY ``nx ny nz``) or, for
generated shapes, from the exact surface (icosphere, torus) or the flat face
(rectangle, cube).  Where a file has none they are **angle-weighted** averages
of the adjacent face normals (Thürmer & Wüthrich 1998, the scheme Mitsuba's
own ``recompute_vertex_normals`` uses): unlike area weighting it does not
depend on how a flat region happens to be split into triangles.

Degenerate (zero-area) triangles are kept — the renderers never hit them —
but contribute nothing to vertex normals and get a finite unit face normal,
so no NaN ever leaves this module.

Why brdfkit reads OBJ and PLY itself rather than through Mitsuba's ``obj``/``ply`` plugins
(already a dependency), measured with Mitsuba 3.9.1: its PLY reader refuses polygon faces (a
quad gives "trailing tokens after end of PLY file"), which the scene format fan-triangulates;
it silently accepts a face list of floats (``property list uchar float vertex_indices`` loads,
truncated) where brdfkit must refuse a silent coercion; a negative face count is reported as
'could not parse "uchar" value … (may be due to non-triangular faces)'; and no message names a
line.  This reader gives ``file:line: what was expected, got what`` for every one of these
(``tests/scene/test_scene_meshes.py``).  It is the only mesh reader in brdfkit.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from brdfkit.errors import UserError, quote

#: A triangle whose doubled area |e1 × e2| is below this fraction of its longest squared edge is
#: degenerate: its normal is then rounding noise (float64 has ~1e-16 relative precision).
DEGENERATE_REL = 1e-12
#: A summed vertex normal shorter than this (the sum of unit vectors times weights ≤ 2π) has
#: cancelled — e.g. a vertex shared by two opposite-facing sheets — and is replaced by a fallback.
NORMAL_CANCEL_EPS = 1e-9
#: The unit normal used when nothing else defines one (isolated vertices, all-degenerate fans).
FALLBACK_NORMAL = (0.0, 0.0, 1.0)
#: Analytic spheres approximated as icospheres (only when a caller asks for a sphere's mesh):
#: level 5 = 20480 faces, a silhouette error under 1e-3 of the radius.
SPHERE_SUBDIVISIONS = 5
#: Most icosphere subdivisions allowed: level 8 has 1,310,720 faces (the top of the 10⁶ scaling study).
MAX_SUBDIVISIONS = 8
#: Most torus segments per direction: 4096² × 2 ≈ 3.4·10⁷ faces, far beyond any useful study.
MAX_TORUS_SEGMENTS = 4096


@dataclass(frozen=True)
class Mesh:
    """A world-space triangle mesh.

    - ``vertices``: ``(V, 3)`` float64 positions;
    - ``faces``: ``(F, 3)`` int64 vertex indices, counter-clockwise seen from the front side
      (the geometric normal ``(v1 − v0) × (v2 − v0)`` points out of the front);
    - ``normals``: ``(V, 3)`` float64 unit shading normals, or ``None`` when the caller passed
      ``vertex_normals=False``;
    - ``face_normals``: ``(F, 3)`` float64 unit geometric normals (finite for degenerate faces too);
    - ``face_areas``: ``(F,)`` float64 areas in world units² (0 for degenerate faces).
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None
    face_normals: np.ndarray
    face_areas: np.ndarray

    @property
    def n_faces(self) -> int:
        return int(self.faces.shape[0])


def build_mesh(vertices, faces, normals, to_world=None, *, vertex_normals: bool = True) -> Mesh:
    """Transform local ``vertices``/``normals`` by ``to_world`` and derive the missing normals.

    ``normals`` (``(V, 3)`` or ``None``) are the file's or the generator's; zero-length ones are
    replaced by angle-weighted normals.  A mirroring ``to_world`` (negative determinant) reverses
    the winding so that the face normals stay on the same side as the shading normals.
    """
    m = np.eye(4) if to_world is None else np.asarray(to_world, dtype=np.float64)
    lin, t = m[:3, :3], m[:3, 3]
    verts = np.asarray(vertices, dtype=np.float64) @ lin.T + t
    faces = np.array(faces, dtype=np.int64).reshape(-1, 3)  # a copy: the file cache's arrays stay untouched
    if np.linalg.det(lin) < 0:
        faces = faces[:, ::-1].copy()
    fn_raw, areas, ok = _face_geometry(verts, faces)
    if normals is not None:
        # Normals are covectors: they transform by the inverse transpose of the linear part.
        nrm = np.asarray(normals, dtype=np.float64) @ np.linalg.inv(lin)
        length = np.linalg.norm(nrm, axis=1)
        good = length > NORMAL_CANCEL_EPS
        nrm = nrm / np.where(good, length, 1.0)[:, None]
        if not np.all(good):
            nrm[~good] = _angle_weighted_normals(verts, faces, fn_raw, ok)[~good]
    else:
        nrm = _angle_weighted_normals(verts, faces, fn_raw, ok)
    face_normals = _finish_face_normals(fn_raw, ok, nrm, faces)
    return Mesh(vertices=verts, faces=faces, normals=nrm if vertex_normals else None,
                face_normals=face_normals, face_areas=areas)


# --- normals ---------------------------------------------------------------------------------------

def _face_geometry(verts: np.ndarray, faces: np.ndarray):
    """Unnormalised face normals, areas and the non-degenerate mask."""
    if faces.size == 0:
        return np.zeros((0, 3)), np.zeros(0), np.zeros(0, dtype=bool)
    p0, p1, p2 = verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]
    cross = np.cross(p1 - p0, p2 - p0)
    twice_area = np.linalg.norm(cross, axis=1)
    longest2 = np.max(np.stack([np.sum((p1 - p0) ** 2, 1), np.sum((p2 - p1) ** 2, 1),
                                np.sum((p0 - p2) ** 2, 1)]), axis=0)
    ok = twice_area > DEGENERATE_REL * longest2
    return cross, np.where(ok, 0.5 * twice_area, 0.0), ok


def _angle_weighted_normals(verts, faces, fn_raw, ok) -> np.ndarray:
    """Per-vertex normals: each face's unit normal weighted by its corner angle at the vertex."""
    n = np.zeros_like(verts)
    fallback = np.broadcast_to(np.asarray(FALLBACK_NORMAL), verts.shape)
    if faces.size == 0:
        return fallback.copy()
    f, fr = faces[ok], fn_raw[ok]
    unit = fr / np.linalg.norm(fr, axis=1, keepdims=True)
    for k in range(3):
        a, b, c = verts[f[:, k]], verts[f[:, (k + 1) % 3]], verts[f[:, (k + 2) % 3]]
        e1, e2 = b - a, c - a
        # atan2(|e1×e2|, e1·e2) is accurate at every angle, unlike acos of a normalised dot.
        angle = np.arctan2(np.linalg.norm(np.cross(e1, e2), axis=1), np.sum(e1 * e2, axis=1))
        for c in range(3):  # bincount scatters-and-adds far faster than np.add.at
            n[:, c] += np.bincount(f[:, k], weights=unit[:, c] * angle, minlength=len(verts))
    length = np.linalg.norm(n, axis=1)
    good = length > NORMAL_CANCEL_EPS
    out = np.where(good[:, None], n / np.where(good, length, 1.0)[:, None], fallback)
    # A vertex whose normals cancelled takes the normal of its first non-degenerate face.
    bad = np.flatnonzero(~good)
    if bad.size:
        first = np.full(len(verts), -1, dtype=np.int64)
        idx = np.repeat(np.arange(len(f)), 3)[::-1]
        first[f.reshape(-1)[::-1]] = idx  # the last write wins: the first face in file order
        has = first[bad] >= 0
        out[bad[has]] = unit[first[bad[has]]]
    return out


def _finish_face_normals(fn_raw, ok, vertex_normals, faces) -> np.ndarray:
    """Unit face normals; a degenerate face takes the mean of its vertex normals, else the fallback."""
    if faces.size == 0:
        return np.zeros((0, 3))
    mean = vertex_normals[faces].sum(axis=1)
    length_m = np.linalg.norm(mean, axis=1)
    fallback = np.where((length_m > NORMAL_CANCEL_EPS)[:, None],
                        mean / np.where(length_m > NORMAL_CANCEL_EPS, length_m, 1.0)[:, None],
                        np.asarray(FALLBACK_NORMAL))
    length = np.linalg.norm(fn_raw, axis=1)
    return np.where(ok[:, None], fn_raw / np.where(ok, length, 1.0)[:, None], fallback)


# --- generated shapes (local space) ----------------------------------------------------------------

def rectangle():
    """Mitsuba's rectangle: the square [-1, 1]² in z = 0, front side +z, 2 triangles."""
    v = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], dtype=np.float64)
    f = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)
    return v, f, np.tile([0.0, 0.0, 1.0], (4, 1))


def cube():
    """Mitsuba's cube: [-1, 1]³, 4 vertices per side (sharp edges), outward normals, 12 triangles."""
    verts, norms, faces = [], [], []
    for axis in range(3):
        for sign in (1.0, -1.0):
            n = np.zeros(3)
            n[axis] = sign
            u = np.zeros(3)
            u[(axis + 1) % 3] = 1.0
            w = np.cross(n, u)  # u × ... chosen so that (u, w, n) is right-handed: CCW seen from outside
            base = len(verts)
            for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                verts.append(n + a * u + b * w)
                norms.append(n)
            faces += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    return np.array(verts), np.array(faces, dtype=np.int64), np.array(norms)


def icosphere(subdivisions: int):
    """Unit icosphere: an icosahedron with each triangle split in 4, ``subdivisions`` times.

    20·4^s faces, 10·4^s + 2 vertices; normals are the exact sphere normals (the positions).
    """
    if not 0 <= subdivisions <= MAX_SUBDIVISIONS:
        raise ValueError(f"icosphere subdivisions: expected an integer in [0, {MAX_SUBDIVISIONS}], "
                         f"got {subdivisions}")
    p = (1.0 + math.sqrt(5.0)) / 2.0
    v = np.array([[-1, p, 0], [1, p, 0], [-1, -p, 0], [1, -p, 0], [0, -1, p], [0, 1, p],
                  [0, -1, -p], [0, 1, -p], [p, 0, -1], [p, 0, 1], [-p, 0, -1], [-p, 0, 1]], dtype=np.float64)
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
                  [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
                  [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]], dtype=np.int64)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    for _ in range(subdivisions):
        # One midpoint per undirected edge, shared by the two faces that meet there.
        edges = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        lo, hi = np.minimum(edges[:, 0], edges[:, 1]), np.maximum(edges[:, 0], edges[:, 1])
        # One int64 key per undirected edge: a 1-D unique is far faster than a row-wise one.
        uniq, inv = np.unique(lo * len(v) + hi, return_inverse=True)
        mid = v[uniq // len(v)] + v[uniq % len(v)]
        mid /= np.linalg.norm(mid, axis=1, keepdims=True)
        m = inv.reshape(-1) + len(v)
        nf = len(f)
        a, b, c = f[:, 0], f[:, 1], f[:, 2]
        ab, bc, ca = m[:nf], m[nf:2 * nf], m[2 * nf:]
        f = np.concatenate([np.stack([a, ab, ca], 1), np.stack([b, bc, ab], 1),
                            np.stack([c, ca, bc], 1), np.stack([ab, bc, ca], 1)])
        v = np.concatenate([v, mid])
    return v, f, v.copy()


def torus(major_radius: float, minor_radius: float, n_major: int, n_minor: int):
    """Torus about the z axis: tube centre circle of radius ``major_radius`` in z = 0.

    ``n_major × n_minor`` vertices on a periodic grid, 2·n_major·n_minor faces, exact normals.
    """
    if not (3 <= n_major <= MAX_TORUS_SEGMENTS and 3 <= n_minor <= MAX_TORUS_SEGMENTS):
        raise ValueError(f"torus segments: expected 2 integers in [3, {MAX_TORUS_SEGMENTS}], "
                         f"got {[n_major, n_minor]}")
    u = np.arange(n_major) * (2 * math.pi / n_major)
    w = np.arange(n_minor) * (2 * math.pi / n_minor)
    uu, ww = np.meshgrid(u, w, indexing="ij")
    nrm = np.stack([np.cos(ww) * np.cos(uu), np.cos(ww) * np.sin(uu), np.sin(ww)], -1).reshape(-1, 3)
    ring = np.stack([np.cos(uu), np.sin(uu), np.zeros_like(uu)], -1).reshape(-1, 3)
    verts = major_radius * ring + minor_radius * nrm
    i, j = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    i, j = i.reshape(-1), j.reshape(-1)
    i1, j1 = (i + 1) % n_major, (j + 1) % n_minor

    def idx(a, b):
        return a * n_minor + b

    # (i, j) → (i+1, j) → (i+1, j+1) runs counter-clockwise seen from outside the tube.
    faces = np.concatenate([np.stack([idx(i, j), idx(i1, j), idx(i1, j1)], 1),
                            np.stack([idx(i, j), idx(i1, j1), idx(i, j1)], 1)])
    return verts, faces, nrm


# --- file readers ----------------------------------------------------------------------------------

def read_mesh(filename) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Read an OBJ or PLY file: local ``(vertices, faces, normals or None)``.

    Cached by path, modification time and size, so loading a scene (which validates its meshes)
    and rendering it read each file once.  Errors are :class:`UserError` naming the file and line.
    OBJ and ASCII PLY are parsed line by line (about 1 s per 10⁵ faces); binary PLY with
    triangles (or any fixed polygon size) is read in one vectorised pass — prefer it for big meshes.
    """
    from brdfkit.io import resolve_input

    path = resolve_input(filename, what="mesh file")
    st = path.stat()
    v, f, n = _read_cached(str(path), st.st_mtime_ns, st.st_size)
    return v, f, n


@lru_cache(maxsize=16)
def _read_cached(path: str, _mtime: int, _size: int):
    suffix = Path(path).suffix.lower()
    try:
        if suffix == ".obj":
            out = read_obj(path)
        elif suffix == ".ply":
            out = read_ply(path)
        else:
            raise UserError(f"{path}: unsupported mesh format {quote(suffix)}; expected '.obj' or '.ply'")
    except OSError as err:  # a regular file the system will not read (an I/O error, a /proc file)
        raise UserError(f"{path}: cannot read the mesh file ({err.strerror or err})") from None
    for a in out:
        if a is not None:
            a.setflags(write=False)  # shared by the cache: nobody may modify it
    return out


def _check_arrays(path, v, f, n) -> None:
    if len(f) == 0:
        raise UserError(f"{path}: no faces")
    if not np.all(np.isfinite(v)):
        raise UserError(f"{path}: vertex positions must be finite numbers")
    if n is not None and not np.all(np.isfinite(n)):
        raise UserError(f"{path}: normals must be finite numbers")


def read_obj(path) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Wavefront OBJ: ``v``, ``vn``, ``vt`` and ``f`` (``a``, ``a/b``, ``a/b/c``, ``a//c``, negative
    indices relative to the end); polygons are fan-triangulated.  ``o g s usemtl mtllib`` and point
    or line elements (``p``, ``l``) are ignored; any other statement is an error.

    Vertices are split per distinct (position, normal) pair, as Mitsuba's reader does, so a sharp
    edge keeps its two normals.  Either every face corner names a normal or none does.
    """
    positions: list[list[float]] = []
    file_normals: list[list[float]] = []
    n_tex = 0
    corners: list[tuple[int, int]] = []  # (position index, normal index or -1)
    tris: list[tuple[int, int, int]] = []
    with_normals: bool | None = None
    first_face_line = 0
    ignored = {"o", "g", "s", "usemtl", "mtllib", "p", "l"}
    try:
        text = Path(path).read_text(encoding="utf-8", errors="strict")
    except UnicodeDecodeError as err:
        raise UserError(f"{path}: not a text OBJ file ({err.reason} at byte {err.start})") from None
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        tok = line.split()
        key, args = tok[0], tok[1:]
        where = f"{path}:{lineno}"
        if key in ("v", "vn"):
            if len(args) < 3 or (key == "vn" and len(args) != 3) or len(args) > 4:
                raise UserError(f"{where}: '{key}' expects 3 numbers, got {quote(' '.join(args))}")
            try:
                xyz = [float(a) for a in args[:3]]
            except ValueError:
                raise UserError(f"{where}: '{key}' expects 3 numbers, got {quote(' '.join(args))}") from None
            if not all(math.isfinite(x) for x in xyz):
                raise UserError(f"{where}: '{key}' expects finite numbers, got {quote(' '.join(args))}")
            (positions if key == "v" else file_normals).append(xyz)
        elif key == "vt":
            n_tex += 1
        elif key == "f":
            if len(args) < 3:
                raise UserError(f"{where}: a face needs at least 3 vertices, got {len(args)}")
            face = []
            for a in args:
                parts = a.split("/")
                if len(parts) > 3 or parts[0] == "":
                    raise UserError(f"{where}: bad face vertex {quote(a)}; expected v, v/vt, v/vt/vn or v//vn")
                try:
                    vi = _obj_index(parts[0], len(positions))
                    if len(parts) >= 2 and parts[1]:
                        _obj_index(parts[1], n_tex)
                    ni = _obj_index(parts[2], len(file_normals)) if len(parts) == 3 and parts[2] else -1
                except (ValueError, IndexError) as err:
                    raise UserError(f"{where}: bad face vertex {quote(a)}: {err}") from None
                has_n = ni >= 0
                if with_normals is None:
                    with_normals, first_face_line = has_n, lineno
                elif with_normals != has_n:
                    raise UserError(f"{where}: face vertex {quote(a)} {'has' if has_n else 'lacks'} a normal, but "
                                    f"line {first_face_line} {'did not' if has_n else 'did'}; either every "
                                    f"face vertex names a normal or none does")
                face.append((vi, ni))
            base = len(corners)
            corners.extend(face)
            for k in range(1, len(face) - 1):  # fan: (0, k, k+1)
                tris.append((base, base + k, base + k + 1))
        elif key in ignored:
            continue
        else:
            raise UserError(f"{path}:{lineno}: unsupported OBJ statement {quote(key)}; "
                            f"supported: v, vn, vt, f (ignored: {', '.join(sorted(ignored))})")
    if not tris:
        raise UserError(f"{path}: no faces ('f' lines)")
    # Merge corners that share (position, normal) into one vertex.
    keys = np.array(corners, dtype=np.int64)
    uniq, inv = np.unique(keys, axis=0, return_inverse=True)
    pos = np.array(positions, dtype=np.float64)
    verts = pos[uniq[:, 0]]
    normals = np.array(file_normals, dtype=np.float64)[uniq[:, 1]] if with_normals else None
    faces = inv.reshape(-1)[np.array(tris, dtype=np.int64)]
    _check_arrays(path, verts, faces, normals)
    return verts, faces, normals


def _obj_index(s: str, count: int) -> int:
    """OBJ's 1-based (or negative, relative) index as a 0-based one, checked against ``count``."""
    if not re.fullmatch(r"[+-]?[0-9]+", s):
        raise ValueError(f"expected an integer index, got {quote(s)}")
    i = int(s)
    j = i - 1 if i > 0 else count + i
    if i == 0 or not 0 <= j < count:
        raise IndexError(f"index {i} out of range (1..{count} defined so far)")
    return j


_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
              "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
              "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}
_PLY_INT_TYPES = tuple(name for name, t in _PLY_TYPES.items() if t[0] != "f")
#: The face element's list of vertex indices, by the names PLY writers use.
_PLY_INDEX_LISTS = ("vertex_indices", "vertex_index")


def read_ply(path) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Stanford PLY, ``ascii 1.0`` or ``binary_little_endian 1.0``.

    Needs a ``vertex`` element with ``x y z`` (optionally ``nx ny nz``) and a ``face`` element with a
    list property ``vertex_indices`` (or ``vertex_index``); polygons are fan-triangulated; other
    elements and properties are read and ignored.
    """
    data = Path(path).read_bytes()
    # --- header -------------------------------------------------------------------------------
    end = re.search(rb"end_header[ \t]*\r?\n", data)
    if not data.startswith(b"ply") or end is None:
        raise UserError(f"{path}: not a PLY file (expected 'ply' on line 1 and an 'end_header' line)")
    header = data[:end.start()].decode("ascii", errors="replace").splitlines()
    body = data[end.end():]
    fmt = None
    elements: list[dict] = []
    for lineno, line in enumerate(header, 1):
        tok = line.split()
        if not tok or tok[0] in ("ply", "comment", "obj_info"):
            continue
        where = f"{path}:{lineno}"
        if tok[0] == "format":
            if len(tok) != 3 or tok[1] not in ("ascii", "binary_little_endian"):
                raise UserError(f"{where}: unsupported PLY format {' '.join(tok[1:])!r}; "
                                f"supported: 'ascii 1.0', 'binary_little_endian 1.0'")
            fmt = tok[1]
        elif tok[0] == "element":
            if len(tok) != 3 or not tok[2].isdigit():
                raise UserError(f"{where}: expected 'element NAME COUNT', got {quote(line.strip())}")
            elements.append({"name": tok[1], "count": int(tok[2]), "props": [], "line": lineno})
        elif tok[0] == "property":
            if not elements:
                raise UserError(f"{where}: 'property' before any 'element'")
            if len(tok) == 5 and tok[1] == "list" and tok[2] in _PLY_TYPES and tok[3] in _PLY_TYPES:
                # A list's length is a count and a face's entries are vertex indices: both integers by the
                # format's own declaration, so a float type is refused, never truncated.
                if _PLY_TYPES[tok[2]][0] == "f":
                    raise UserError(f"{where}: list property {quote(tok[4])} declares its count as {quote(tok[2])}; a "
                                    f"count is an integer type ({', '.join(_PLY_INT_TYPES)})")
                if tok[4] in _PLY_INDEX_LISTS and _PLY_TYPES[tok[3]][0] == "f":
                    raise UserError(f"{where}: {quote(tok[4])} declares its vertex indices as {quote(tok[3])}; indices "
                                    f"are an integer type ({', '.join(_PLY_INT_TYPES)})")
                elements[-1]["props"].append((tok[4], _PLY_TYPES[tok[2]], _PLY_TYPES[tok[3]]))
            elif len(tok) == 3 and tok[1] in _PLY_TYPES:
                elements[-1]["props"].append((tok[2], _PLY_TYPES[tok[1]], None))
            else:
                raise UserError(f"{where}: bad property {quote(line.strip())}; types: {', '.join(_PLY_TYPES)}")
        else:
            raise UserError(f"{where}: unknown PLY header keyword {quote(tok[0])}")
    if fmt is None:
        raise UserError(f"{path}: PLY header has no 'format' line")
    names = [e["name"] for e in elements]
    if "vertex" not in names or "face" not in names:
        raise UserError(f"{path}: PLY needs 'vertex' and 'face' elements, found {names}")
    header_lines = len(header) + 1  # the body starts on the line after end_header
    values: dict[str, dict[str, object]] = {}
    face_lines: list[int] = []  # ASCII: the line of each face, for messages
    trailing = ""  # what follows the last declared element: a count that lies
    if fmt == "ascii":
        lines = body.decode("ascii", errors="replace").splitlines()
        cursor = 0
        for e in elements:
            rows = []
            for _ in range(e["count"]):
                while cursor < len(lines) and not lines[cursor].strip():
                    cursor += 1
                if cursor >= len(lines):
                    _ply_ascii_element(path, e, rows)  # a bad line before the end is the better message
                    raise UserError(f"{path}: file ends inside element {quote(e['name'])} "
                                    f"(expected {e['count']} lines)")
                rows.append((header_lines + cursor + 1, lines[cursor].split()))
                cursor += 1
            values[e["name"]] = _ply_ascii_element(path, e, rows)
            if e["name"] == "face":
                face_lines = [lineno for lineno, _ in rows]
        extra = [i for i in range(cursor, len(lines)) if lines[i].strip()]
        if extra:
            trailing = (f"{path}:{header_lines + extra[0] + 1}: {len(extra)} more line(s) after the last element "
                        f"({_declared(elements)} declared); the header's "
                        f"counts must match the file")
    else:
        offset = 0
        for e in elements:
            offset, values[e["name"]] = _ply_binary_element(path, e, body, offset)
        if offset != len(body):
            trailing = (f"{path}: {len(body) - offset} byte(s) after the last element "
                        f"({_declared(elements)} declared); the header's "
                        f"counts must match the file")
    # --- assemble -----------------------------------------------------------------------------
    vert = values["vertex"]
    for k in ("x", "y", "z"):
        if k not in vert:
            raise UserError(f"{path}: PLY vertex element lacks property {quote(k)}")
    verts = np.stack([np.asarray(vert[k], dtype=np.float64) for k in ("x", "y", "z")], 1)
    normals = None
    if all(k in vert for k in ("nx", "ny", "nz")):
        normals = np.stack([np.asarray(vert[k], dtype=np.float64) for k in ("nx", "ny", "nz")], 1)
    face = values["face"]
    key = next((k for k in _PLY_INDEX_LISTS if k in face), None)
    if key is None:
        raise UserError(f"{path}: PLY face element lacks a 'vertex_indices' list property")

    def at(fi: int) -> str:
        return f"{path}:{face_lines[fi]}: face {fi}" if fi < len(face_lines) else f"{path}: face {fi}"

    tris = []
    for fi, poly in enumerate(face[key]):
        poly = np.asarray(poly, dtype=np.int64)
        if len(poly) < 3:
            raise UserError(f"{at(fi)} has {len(poly)} vertices; at least 3 are needed")
        bad = poly[(poly < 0) | (poly >= len(verts))]
        if bad.size:
            raise UserError(f"{at(fi)}: face vertex index {int(bad[0])} out of range [0, {len(verts) - 1}]")
        tris.append(np.stack([np.repeat(poly[0], len(poly) - 2), poly[1:-1], poly[2:]], 1))
    faces = np.concatenate(tris) if tris else np.zeros((0, 3), dtype=np.int64)
    if trailing:
        raise UserError(trailing)
    _check_arrays(path, verts, faces, normals)
    return verts, faces, normals


def _declared(elements) -> str:
    return ", ".join(f"{e['count']} {e['name']!r}" for e in elements)


def _ply_int(text: str, t: str) -> int:
    """An ASCII PLY integer of declared type ``t`` (``"u1"``, ``"i4"`` …): a ValueError if it is not an
    integer (``2.0``) or does not fit the type (``-1`` as ``uchar``)."""
    value = int(text)
    info = np.iinfo(np.dtype(t))
    if not info.min <= value <= info.max:
        raise ValueError(f"{value} does not fit the declared type (range {info.min} to {info.max})")
    return value


def _ply_ascii_element(path, e, rows) -> dict:
    out: dict[str, list] = {p[0]: [] for p in e["props"]}
    for lineno, tok in rows:
        i = 0
        try:
            for name, t, item in e["props"]:
                if item is None:
                    out[name].append(float(tok[i]) if t.startswith("f") else _ply_int(tok[i], t))
                    i += 1
                else:
                    n = _ply_int(tok[i], t)
                    out[name].append([float(x) if item.startswith("f") else _ply_int(x, item)
                                      for x in tok[i + 1:i + 1 + n]])
                    if len(out[name][-1]) != n:
                        raise IndexError
                    i += 1 + n
        except (IndexError, ValueError) as err:
            why = f" ({err})" if "declared type" in str(err) else ""
            raise UserError(f"{path}:{lineno}: bad {quote(e['name'])} line {quote(' '.join(tok))}{why}; expected "
                            f"{', '.join(p[0] for p in e['props'])}") from None
        if i != len(tok):
            raise UserError(f"{path}:{lineno}: {len(tok) - i} extra values on a {quote(e['name'])} line")
    return out


def _ply_binary_element(path, e, body: bytes, offset: int):
    props, count = e["props"], e["count"]
    short = UserError(f"{path}: file ends inside element {quote(e['name'])} ({count} expected)")
    if all(item is None for _, _, item in props):
        # Fixed-size records: one vectorised read.
        dt = np.dtype([(name, "<" + t) for name, t, _ in props])
        if offset + dt.itemsize * count > len(body):
            raise short
        arr = np.frombuffer(body, dtype=dt, count=count, offset=offset)
        return offset + dt.itemsize * count, {name: arr[name] for name, _, _ in props}
    if len(props) == 1 and count:
        # A single list property (the usual face element): fast path when every list has one length.
        name, ct, it = props[0]
        csize = np.dtype(ct).itemsize
        if offset + csize > len(body):
            raise short
        n0 = int(np.frombuffer(body, dtype="<" + ct, count=1, offset=offset)[0])
        if n0 < 0:
            raise UserError(f"{path}: element {quote(e['name'])} 0: list {quote(name)} has a negative length {n0}")
        rec = np.dtype([("n", "<" + ct), ("i", "<" + it, (n0,))])
        if offset + rec.itemsize * count <= len(body):
            arr = np.frombuffer(body, dtype=rec, count=count, offset=offset)
            if np.all(arr["n"] == n0):
                return offset + rec.itemsize * count, {name: arr["i"].astype(np.int64)}
    out: dict[str, list] = {p[0]: [] for p in props}
    for _ in range(count):
        for name, t, item in props:
            if item is None:
                size = np.dtype(t).itemsize
                if offset + size > len(body):
                    raise short
                out[name].append(np.frombuffer(body, "<" + t, 1, offset)[0])
                offset += size
            else:
                csize, isize = np.dtype(t).itemsize, np.dtype(item).itemsize
                if offset + csize > len(body):
                    raise short
                n = int(np.frombuffer(body, "<" + t, 1, offset)[0])
                if n < 0:
                    raise UserError(f"{path}: element {quote(e['name'])} {len(out[name])}: list {quote(name)} has a "
                                    f"negative length {n}")
                offset += csize
                if offset + n * isize > len(body):
                    raise short
                out[name].append(np.frombuffer(body, "<" + item, n, offset).copy())
                offset += n * isize
    return offset, out

