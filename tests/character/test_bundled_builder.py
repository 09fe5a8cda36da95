"""The builder's meshes: closed surfaces (no holes) and smooth-shading normals."""

from __future__ import annotations

import numpy as np
import pytest

from tools.character_builder.assemble import build_pieces
from tools.character_builder.head import MOUTH_HALF_WIDTH, MOUTH_Y

pytestmark = pytest.mark.slow

CLOSED = {
    "sweater",
    "collar",
    "hem",
    "trousers",
    "left_shoe",
    "right_shoe",
    "left_hand",
    "right_hand",
}


@pytest.fixture(scope="module")
def pieces():
    return {p.name: p for p in build_pieces()}


def _boundary(piece) -> np.ndarray:
    f = piece.geometry.faces
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    edges, count = np.unique(e, axis=0, return_counts=True)
    return edges[count == 1]


@pytest.mark.parametrize("name", sorted(CLOSED))
def test_body_parts_are_closed(pieces, name):
    assert _boundary(pieces[name]).size == 0


def test_the_head_and_its_mouth_cavity_are_closed(pieces):
    """The cavity continues the skin through the lips' slit: no border anywhere."""
    head = pieces["head"]
    assert _boundary(head).size == 0
    # the slit is there, closed from inside: the cavity (material slot 2) joins the inner lips
    # (slot 1), all of it behind the lips
    p = head.geometry.positions
    faces = head.geometry.faces
    cavity, lips = faces[head.face_material == 2], faces[head.face_material == 1]
    assert cavity.size and p[cavity][:, :, 2].max() < p[lips][:, :, 2].max() - 0.004
    assert np.intersect1d(cavity, lips).size > 20


def test_the_teeth_and_tongue_are_inside_the_cavity(pieces):
    """Every vertex of the teeth and the tongue is behind the lips and inside the mouth."""
    for name in ("teeth_upper", "teeth_lower", "tongue"):
        p = pieces[name].geometry.positions
        assert p[:, 2].max() < 0.068, name
        assert np.abs(p[:, 0]).max() < MOUTH_HALF_WIDTH + 0.005, name
        assert np.abs(p[:, 1] - MOUTH_Y).max() < 0.045, name


@pytest.mark.parametrize("name", ["head", "sweater", "left_hand", "trousers"])
def test_normals_are_unit_and_smooth(pieces, name):
    g = pieces[name].geometry
    np.testing.assert_allclose(np.linalg.norm(g.normals, axis=1), 1.0, atol=1e-6)
    f = g.faces
    # neighbouring vertices' normals differ little: smooth shading, not facets
    cos = np.einsum("ij,ij->i", g.normals[f[:, 0]], g.normals[f[:, 1]])
    assert np.median(cos) > 0.97
    # triangles face outward (agree with the vertex normals)
    p = g.positions
    fn = np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]])
    assert np.mean(np.einsum("ij,ij->i", fn, g.normals[f].sum(axis=1)) > 0) > 0.999


def test_skin_weights_blend_over_the_joints(pieces):
    """Vertices near the elbow mix upper and lower arm (no hard seam, no candy wrapper)."""
    from tools.character_builder.rig import REST
    from tools.character_builder.weights import BONE_INDEX

    sweater = pieces["sweater"]
    p = sweater.geometry.positions
    near = np.linalg.norm(p - REST["leftLowerArm"], axis=1) < 0.05
    w = np.zeros(p.shape[0])
    for k in range(4):
        w += np.where(sweater.joints[:, k] == BONE_INDEX["leftLowerArm"], sweater.weights[:, k], 0)
    mixed = (w[near] > 0.15) & (w[near] < 0.85)
    assert mixed.mean() > 0.3


def _sphere_mesh():
    from tools.character_builder.mesher import mesh_sdf
    from tools.character_builder.sdf import sphere

    axis = np.linspace(-0.012, 0.012, 13)
    return mesh_sdf(sphere((0.0, 0.0, 0.0), 0.009), axis, axis, axis), sphere((0, 0, 0), 0.009)


@pytest.mark.parametrize("share", [0.0, 0.1, 0.5, 1.0])
def test_refining_faces_keeps_a_closed_surface_closed_and_outward(share):
    from tools.character_builder.meshops import refine_faces

    m, field = _sphere_mesh()
    marked = m.positions[m.faces].mean(axis=1)[:, 0] < -0.009 + 0.018 * share
    r = refine_faces(m, field, marked)
    assert r.faces.shape[0] >= m.faces.shape[0] + 3 * int(marked.sum())
    f = r.faces
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, count = np.unique(e, axis=0, return_counts=True)
    assert (count == 2).all()  # no T-junctions, no holes
    p = r.positions
    np.testing.assert_allclose(p[: m.positions.shape[0]], m.positions)
    np.testing.assert_allclose(np.linalg.norm(p[m.positions.shape[0] :], axis=1), 0.009, atol=1e-6)
    fn = np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]])
    assert (np.einsum("ij,ij->i", fn, p[f].mean(axis=1)) > 0).all()


def test_the_border_loop_follows_the_winding_and_refuses_closed_meshes():
    from tools.character_builder.meshops import boundary_loop

    m, _ = _sphere_mesh()
    with pytest.raises(ValueError, match="no open border"):
        boundary_loop(m.faces)
    top = m.positions[m.faces].mean(axis=1)[:, 1] > 0.004
    faces = m.faces[~top]
    loop = boundary_loop(faces)
    used = set(map(tuple, np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])))
    assert all((int(a), int(b)) in used for a, b in zip(loop, np.roll(loop, -1), strict=True))
    assert len(set(loop.tolist())) == loop.size
    with pytest.raises(ValueError, match="open borders"):
        boundary_loop(m.faces[np.abs(m.positions[m.faces].mean(axis=1)[:, 1]) < 0.004])
