"""Meshes: hand-checked OBJ/PLY files, generated shapes, normals, degenerate faces, transforms, errors."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from brdfkit.brdf import Lambert
from brdfkit.errors import UserError
from brdfkit.scene import meshes
from brdfkit.scene.meshes import FALLBACK_NORMAL, build_mesh, read_mesh
from brdfkit.scene.shapes import triangulate
from brdfkit.scene.model import AreaLight, Shape


def signed_volume(m) -> float:
    """Divergence theorem: positive for a closed mesh wound counter-clockwise seen from outside."""
    p0, p1, p2 = (m.vertices[m.faces[:, k]] for k in range(3))
    return float(np.sum(np.einsum("ij,ij->i", p0, np.cross(p1, p2))) / 6.0)


def assert_closed(faces: np.ndarray) -> None:
    """Every directed edge appears once and its reverse once: closed, consistently oriented."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    directed = {tuple(x) for x in e.tolist()}
    assert len(directed) == len(e)
    assert all((b, a) in directed for a, b in directed)


def assert_unit(a: np.ndarray) -> None:
    assert np.all(np.isfinite(a))
    assert np.allclose(np.linalg.norm(a, axis=1), 1.0, atol=1e-12)


# --- OBJ ------------------------------------------------------------------------------------------

def test_obj_hand_checked_quad(tmp_path):
    p = tmp_path / "quad.obj"
    p.write_text("# a unit square as one polygon\no square\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                 "vt 0 0\nvn 0 0 2\ns off\nf 1/1/1 2/1/1 3/1/1 -1/1/-1\n")
    v, f, n = read_mesh(p)
    assert v.tolist() == [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
    assert f.tolist() == [[0, 1, 2], [0, 2, 3]]  # fan from the first corner
    assert n.tolist() == [[0, 0, 2]] * 4  # as in the file; normalised by build_mesh
    m = build_mesh(v, f, n)
    assert m.face_areas.tolist() == [0.5, 0.5]
    assert m.normals.tolist() == [[0, 0, 1]] * 4
    assert m.face_normals.tolist() == [[0, 0, 1]] * 2


def test_obj_splits_vertices_with_two_normals(tmp_path):
    p = tmp_path / "crease.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvn 0 0 1\nvn 1 0 0\n"
                 "f 1//1 2//1 3//1\nf 1//2 3//2 4//2\n")
    v, f, n = read_mesh(p)
    assert len(v) == 6  # the shared edge 1–3 keeps both normals
    assert np.array_equal(v[f], [[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 0], [0, 1, 0], [0, 0, 1]]])
    assert np.array_equal(n[f][0], [[0, 0, 1]] * 3) and np.array_equal(n[f][1], [[1, 0, 0]] * 3)


CORNER_OBJ = """\
v 0 0 0
v 1 0 0
v 0 1 0
v 0 0 1
v 1 1 0
f 1 2 5
f 1 5 3
f 1 3 4
f 1 4 2
"""


def test_angle_weighted_normals_hand_checked(tmp_path):
    # A cube corner at the origin whose z = 0 side is split in two triangles (45° each at the
    # origin); the x = 0 and y = 0 sides are one triangle each (90°).  Angle weighting gives the
    # symmetric (1, 1, 1)/√3 however the sides are split; area weighting would give (1, 1, 2)/√6.
    p = tmp_path / "corner.obj"
    p.write_text(CORNER_OBJ)
    m = build_mesh(*read_mesh(p))
    assert np.allclose(m.normals[0], np.ones(3) / math.sqrt(3), atol=1e-15)
    assert np.allclose(m.face_normals, [[0, 0, 1], [0, 0, 1], [1, 0, 0], [0, 1, 0]], atol=0)


@pytest.mark.parametrize("text, message", [
    ("v 0 0\n", "quad.obj:1: 'v' expects 3 numbers, got '0 0'"),
    ("v 0 0 x\n", "quad.obj:1: 'v' expects 3 numbers, got '0 0 x'"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "quad.obj:4: a face needs at least 3 vertices, got 2"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "quad.obj:4: bad face vertex '4': index 4 out of range (1..3 defined so far)"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", "quad.obj:4: bad face vertex '0': index 0 out of range (1..3 defined so far)"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3\n",
     "quad.obj:5: face vertex '3' lacks a normal, but line 5 did; either every face vertex names a normal or none does"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\ncurv 0 1 1 2\n", "quad.obj:4: unsupported OBJ statement 'curv'"),
    ("v 0 0 0\nv 1 0 0\n", "quad.obj: no faces ('f' lines)"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/2 2 3\n", "quad.obj:4: bad face vertex '1/2': index 2 out of range (1..0 defined so far)"),
])
def test_obj_errors_name_file_and_line(tmp_path, text, message):
    p = tmp_path / "quad.obj"
    p.write_text(text)
    with pytest.raises(UserError) as info:
        read_mesh(p)
    assert str(info.value).startswith(f"{tmp_path / message.split(':')[0]}"), info.value
    assert message.split("quad.obj", 1)[1] in str(info.value)


# --- PLY ------------------------------------------------------------------------------------------

def ply_header(fmt: str, n_vert: int, n_face: int) -> str:
    return (f"ply\nformat {fmt} 1.0\ncomment hand-made\nelement vertex {n_vert}\nproperty float x\n"
            "property float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
            "property uchar red\n"
            f"element face {n_face}\nproperty list uchar int vertex_indices\n"
            "element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n")


PLY_VERTS = [(0, 0, 0, 0, 0, 1, 255), (1, 0, 0, 0, 0, 1, 0), (1, 1, 0, 0, 0, 1, 7), (0, 1, 0, 0, 0, 1, 9),
             (0.5, 0.5, 1, 0, 0, 0, 1)]
PLY_FACES = [(0, 1, 2, 3), (0, 1, 4)]  # a quad (fan-triangulated) and a triangle; last vertex normal zero


def write_ascii_ply(path, faces=PLY_FACES):
    body = "".join(" ".join(map(str, v)) + "\n" for v in PLY_VERTS)
    body += "".join(f"{len(f)} " + " ".join(map(str, f)) + "\n" for f in faces)
    body += "0 1\n"
    path.write_text(ply_header("ascii", len(PLY_VERTS), len(faces)) + body)


def write_binary_ply(path, faces=PLY_FACES):
    body = b"".join(struct.pack("<6fB", *v) for v in PLY_VERTS)
    body += b"".join(struct.pack(f"<B{len(f)}i", len(f), *f) for f in faces)
    body += struct.pack("<2i", 0, 1)
    path.write_bytes(ply_header("binary_little_endian", len(PLY_VERTS), len(faces)).encode() + body)


@pytest.mark.parametrize("faces", [PLY_FACES, [(0, 1, 2), (0, 2, 3), (0, 1, 4)]], ids=["mixed", "triangles"])
def test_ply_ascii_and_binary_hand_checked(tmp_path, faces):
    write_ascii_ply(tmp_path / "a.ply", faces)
    write_binary_ply(tmp_path / "b.ply", faces)
    for name in ("a.ply", "b.ply"):
        v, f, n = read_mesh(tmp_path / name)
        assert v.tolist() == [list(p[:3]) for p in PLY_VERTS]
        assert f.tolist() == [[0, 1, 2], [0, 2, 3], [0, 1, 4]]
        assert n.tolist() == [list(p[3:6]) for p in PLY_VERTS]
        m = build_mesh(v, f, n)
        # The zero-length file normal of vertex 4 is replaced by its computed one (its only face's).
        tri = v[[0, 1, 4]]
        expect = np.cross(tri[1] - tri[0], tri[2] - tri[0])
        assert np.allclose(m.normals[4], expect / np.linalg.norm(expect), atol=1e-15)
        assert m.normals[:4].tolist() == [[0, 0, 1]] * 4


def _ply_error(tmp_path, data: bytes) -> str:
    p = tmp_path / "m.ply"
    p.write_bytes(data)
    with pytest.raises(UserError) as info:
        read_mesh(p)
    return str(info.value)


def test_ply_errors(tmp_path):
    base = ply_header("ascii", 5, 2)
    assert "unsupported PLY format 'binary_big_endian 1.0'" in _ply_error(
        tmp_path, base.replace("ascii", "binary_big_endian").encode())
    assert _ply_error(tmp_path, b"hello\n").endswith("not a PLY file (expected 'ply' on line 1 and an 'end_header' line)")
    msg = _ply_error(tmp_path, (base + "0 0 0 0 0 1 1\n0 0 zero 0 0 1 1\n").encode())
    assert msg.startswith(f"{tmp_path / 'm.ply'}:19: bad 'vertex' line '0 0 zero 0 0 1 1'"), msg
    assert "file ends inside element 'vertex'" in _ply_error(tmp_path, (base + "0 0 0 0 0 1 1\n").encode())
    write_binary_ply(tmp_path / "m.ply")
    data = (tmp_path / "m.ply").read_bytes()
    assert "file ends inside element" in _ply_error(tmp_path, data[:-12])
    bad_index = base + "".join(" ".join(map(str, v)) + "\n" for v in PLY_VERTS) + "3 0 1 5\n3 0 1 2\n0 1\n"
    assert _ply_error(tmp_path, bad_index.encode()).endswith("face vertex index 5 out of range [0, 4]")
    no_face = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n0\n"
    assert "PLY needs 'vertex' and 'face' elements, found ['vertex']" in _ply_error(tmp_path, no_face.encode())


def test_unsupported_extension_and_missing_file(tmp_path):
    with pytest.raises(UserError, match="no such mesh file"):
        read_mesh(tmp_path / "none.obj")
    (tmp_path / "m.off").write_text("OFF")
    with pytest.raises(UserError, match=r"unsupported mesh format '\.off'; expected '\.obj' or '\.ply'"):
        read_mesh(tmp_path / "m.off")


def test_file_cache_sees_edits(tmp_path):
    p = tmp_path / "quad.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    assert read_mesh(p)[0][1].tolist() == [1, 0, 0]
    p.write_text("v 0 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\n# longer, so the size differs\n")
    assert read_mesh(p)[0][1].tolist() == [2, 0, 0]


# --- generated shapes -------------------------------------------------------------------------------

@pytest.mark.parametrize("s", [0, 1, 3])
def test_icosphere(s):
    v, f, n = meshes.icosphere(s)
    assert (len(v), len(f)) == (10 * 4 ** s + 2, 20 * 4 ** s)
    assert np.allclose(np.linalg.norm(v, axis=1), 1.0, atol=1e-15)
    assert_closed(f)
    m = build_mesh(v, f, n)
    assert np.all(np.einsum("ij,ij->i", m.face_normals, v[f].mean(axis=1)) > 0)  # outward
    assert signed_volume(m) > 0
    # An inscribed convex polyhedron lies between the unit sphere and the ball of its inradius
    # (the nearest face plane), so its volume does too: 4π/3·r_in³ < V < 4π/3.
    r_in = float(np.min(np.einsum("ij,ij->i", m.face_normals, v[f[:, 0]])))
    assert 0 < r_in < 1
    assert 4 * math.pi / 3 * r_in ** 3 < signed_volume(m) < 4 * math.pi / 3


def test_torus():
    R, r, nu, nv = 2.0, 0.5, 64, 32
    v, f, n = meshes.torus(R, r, nu, nv)
    assert (len(v), len(f)) == (nu * nv, 2 * nu * nv)
    assert_closed(f)
    m = build_mesh(v, f, n)
    assert_unit(m.normals)
    # Exact normals: the direction from the tube's centre circle to the vertex.
    ring = v.copy()
    ring[:, 2] = 0
    ring = R * ring / np.linalg.norm(ring, axis=1, keepdims=True)
    assert np.allclose(m.normals, (v - ring) / r, atol=1e-12)
    assert np.all(np.einsum("ij,ij->i", m.face_normals, m.normals[f].mean(axis=1)) > 0.95)
    # Volume and area converge to Pappus' values at second order: halving the segment size
    # divides the error by about 4.
    fine = build_mesh(*meshes.torus(R, r, 2 * nu, 2 * nv))
    for measure, exact in ((signed_volume, 2 * math.pi ** 2 * R * r * r),
                           (lambda x: x.face_areas.sum(), 4 * math.pi ** 2 * R * r)):
        coarse_err, fine_err = exact - measure(m), exact - measure(fine)
        assert 0 < coarse_err < 1e-2 * exact
        assert 3.5 < coarse_err / fine_err < 4.5


def test_rectangle_and_cube():
    m = build_mesh(*meshes.rectangle())
    assert m.face_areas.sum() == 4.0 and m.face_normals.tolist() == [[0, 0, 1]] * 2
    c = build_mesh(*meshes.cube())
    assert len(c.vertices) == 24 and len(c.faces) == 12
    assert c.face_areas.sum() == 24.0 and signed_volume(c) == pytest.approx(8.0, abs=1e-12)
    centroid_dir = c.vertices[c.faces].mean(axis=1)
    assert np.all(np.einsum("ij,ij->i", c.face_normals, centroid_dir) > 0)
    assert np.array_equal(c.normals[c.faces[:, 0]], c.face_normals)  # sharp edges: flat normals


# --- transforms and robustness ------------------------------------------------------------------

def test_normals_transform_by_inverse_transpose():
    a, b, c = 1.0, 2.0, 3.0
    m = build_mesh(*meshes.icosphere(2), np.diag([a, b, c, 1.0]))
    x = m.vertices
    expect = x / np.array([a * a, b * b, c * c])  # the ellipsoid's gradient
    expect /= np.linalg.norm(expect, axis=1, keepdims=True)
    assert np.allclose(m.normals, expect, atol=1e-12)


def test_mirroring_transform_keeps_faces_outward():
    m = build_mesh(*meshes.cube(), np.diag([-1.0, 2.0, 1.0, 1.0]))
    assert signed_volume(m) == pytest.approx(16.0, abs=1e-12)
    assert np.allclose(m.normals[m.faces[:, 0]], m.face_normals, atol=1e-15)


def test_degenerate_and_cancelling_triangles_stay_finite():
    v = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [5, 5, 5]], dtype=float)
    f = np.array([[0, 1, 2],    # collinear: zero area
                  [0, 0, 3],    # repeated vertex
                  [0, 1, 3],    # a real triangle, normal +z
                  [0, 3, 1]])   # the same triangle reversed: at its vertices the normals cancel
    m = build_mesh(v, f, None)
    for a in (m.normals, m.face_normals):
        assert_unit(a)
    assert m.face_areas.tolist() == [0.0, 0.0, 0.5, 0.5]
    # Cancelled vertex normals fall back to their first non-degenerate face, +z.
    assert m.normals[[0, 1, 3]].tolist() == [[0, 0, 1]] * 3
    # Vertex 2 lies only on the degenerate face, vertex 4 on none: the fallback normal.
    assert m.normals[2].tolist() == list(FALLBACK_NORMAL) and m.normals[4].tolist() == list(FALLBACK_NORMAL)
    assert m.face_normals[2].tolist() == [0, 0, 1] and m.face_normals[3].tolist() == [0, 0, -1]


# --- triangulate(shape) -------------------------------------------------------------------------

def test_triangulate_shapes_in_world_space(tmp_path):
    mat = Lambert(0.5)
    to_world = np.eye(4)
    to_world[:3, 3] = [1, 2, 3]
    torus = triangulate(Shape("torus", mat, {"major_radius": 1.0, "minor_radius": 0.25, "segments": (12, 6)},
                              to_world))
    assert np.allclose(torus.vertices.mean(axis=0), [1, 2, 3], atol=1e-12)
    ico = triangulate(Shape("icosphere", mat, {"subdivisions": 1}), vertex_normals=False)
    assert ico.normals is None and ico.n_faces == 80
    sphere = triangulate(Shape("sphere", mat, {"center": (0, 0, 1), "radius": 2.0}))
    assert sphere.n_faces == 20 * 4 ** meshes.SPHERE_SUBDIVISIONS
    assert np.allclose(np.linalg.norm(sphere.vertices - [0, 0, 1], axis=1), 2.0)
    assert np.allclose(sphere.normals, (sphere.vertices - [0, 0, 1]) / 2.0)
    light = triangulate(AreaLight("rectangle", (1.0, 1.0, 1.0), to_world=np.diag([2.0, 2.0, 1.0, 1.0])))
    assert light.face_areas.sum() == 16.0
    (tmp_path / "c.obj").write_text(CORNER_OBJ)
    mesh = triangulate(Shape("mesh", mat, {"filename": str(tmp_path / "c.obj")}, to_world))
    assert np.allclose(mesh.vertices[0], [1, 2, 3]) and mesh.n_faces == 4
    assert np.all(np.isfinite(mesh.face_normals))
