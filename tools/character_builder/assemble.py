"""Build every piece of the bundled character: meshes, materials, skin weights and morphs."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from tools.character_builder import bands, body, face, head, mouth, teeth, tongue
from tools.character_builder.eyes import eye_parts, tuck_lids, vertex_normals
from tools.character_builder.materials import MATERIALS, srgb
from tools.character_builder.mesher import RadialWarp, TriMesh, gradient, mesh_sdf
from tools.character_builder.meshops import (
    boundary_loop,
    boundary_vertices,
    mirror_x,
    refine_faces,
    snap_border,
)
from tools.character_builder.rig import BONES, REST
from tools.character_builder.weights import BONE_INDEX, finalise, labelled_weights
from woz_app.motion.pose import FloatArray

__all__ = ["Piece", "build_pieces"]

IntArray = npt.NDArray[np.int64]


@dataclass
class Piece:
    """One meshed piece with per-face material names, skin weights and morph deltas.

    ``mesh`` is ``"face"`` for pieces carrying morph targets, else ``"body"``.
    ``morphs`` maps a morph name to ``(position deltas, normal deltas)``, each ``(n, 3)``.
    """

    name: str
    mesh: str
    geometry: TriMesh
    face_material: IntArray
    materials: tuple[str, ...]
    joints: IntArray
    weights: FloatArray
    morphs: dict[str, tuple[FloatArray, FloatArray]] = field(default_factory=dict)
    colors: dict[int, FloatArray] | None = None
    """Optional linear RGBA vertex colours ``(n, 4)`` per material slot (multiplied by the
    material colour); a slot's primitive takes its colours from its own array."""


def _uniform(grid: tuple[FloatArray, FloatArray, FloatArray], step: float) -> list[FloatArray]:
    return [np.arange(a.min(), a.max() + step * 0.5, step) for a in grid]


def _swap_side(name: str) -> str:
    if name.startswith("left"):
        return "right" + name[4:]
    if name.startswith("right"):
        return "left" + name[5:]
    return name


def _part_piece(part: body.Part, step: float, mirror: bool, width: float) -> list[Piece]:
    ax = _uniform(part.grid, step)
    m = mesh_sdf(part.field, ax[0], ax[1], ax[2])
    labels = part.material(m.positions[m.faces].mean(axis=1))
    dense = labelled_weights(m.positions, part.labels, width=width)
    joints, weights = finalise(dense)
    out = [
        Piece(
            part.name if not mirror else "left_" + part.name,
            "body",
            m,
            labels,
            part.materials,
            joints,
            weights,
        )
    ]
    if mirror:
        perm = np.array([BONE_INDEX[_swap_side(b)] for b in BONES])
        mm = mirror_x(m)
        out.append(
            Piece(
                "right_" + part.name,
                "body",
                mm,
                labels.copy(),
                part.materials,
                perm[joints],
                weights.copy(),
            )
        )
    return out


def _dense(n: int, pairs: dict[str, FloatArray]) -> FloatArray:
    d = np.zeros((n, len(BONES)))
    for b, w in pairs.items():
        d[:, BONE_INDEX[b]] += w
    return d


def _ss(e0: float, e1: float, x: FloatArray) -> FloatArray:
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return np.asarray(t * t * (3.0 - 2.0 * t))


def _head_weights(p: FloatArray, jaw: FloatArray) -> FloatArray:
    y, z = p[:, 1], p[:, 2]
    t = _ss(1.44, 1.5, y + 0.5 * np.maximum(z + 0.01, 0.0))
    u = _ss(1.37, 1.43, y)
    return _dense(
        p.shape[0],
        {
            "head": t * (1.0 - jaw),
            "jaw": t * jaw,
            "neck": (1.0 - t) * u,
            "upperChest": (1.0 - t) * (1.0 - u),
        },
    )


def _field_morphs(
    p: FloatArray, faces: IntArray, jaw: FloatArray, names: tuple[str, ...]
) -> dict[str, tuple[FloatArray, FloatArray]]:
    return _morphs(p, faces, {name: face.field_deltas(name, p, jaw) for name in names})


def _morphs(
    p: FloatArray, faces: IntArray, deltas: dict[str, FloatArray]
) -> dict[str, tuple[FloatArray, FloatArray]]:
    """Return ``name → (position deltas, normal deltas)``; normals follow the moved faces."""
    n0 = vertex_normals(p, faces) if faces.size else np.zeros_like(p)
    out = {}
    for name, d in deltas.items():
        if faces.size:
            dn = vertex_normals(p + d, faces) - n0
        else:
            dn = np.zeros_like(p)
        dn[np.linalg.norm(d, axis=1) < 1e-7] = 0.0
        out[name] = (d, dn)
    return out


def _mouth_region(m: TriMesh) -> npt.NDArray[np.bool_]:
    """Faces of the lips and round them (refined once more than the rest of the face)."""
    c = m.positions[m.faces].mean(axis=1)
    d = (c - np.array([0.0, head.MOUTH_Y, 0.072])) / np.array([0.034, 0.016, 0.024])
    return np.asarray((np.einsum("ij,ij->i", d, d) < 1.0) & (c[:, 2] > 0.045))


def _head_pieces() -> list[Piece]:
    part = head.head_part()
    coarse = 0.009
    warp = RadialWarp((0.0, 1.566, 0.06), 0.05, 0.035, 0.0033, coarse, (1.45, 1.3, 1.0))
    lo, hi = np.array([-0.11, 1.345, -0.155]), np.array([0.11, 1.72, 0.118])
    # the grid must cover the whole box once mapped: sample the box surface densely
    g = np.linspace(0.0, 1.0, 12)
    gx, gy, gz = np.meshgrid(g, g, g, indexing="ij")
    box = lo + np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1) * (hi - lo)
    cu = warp.inverse(box)
    axes = [np.arange(cu.min(0)[i], cu.max(0)[i] + coarse, coarse) for i in range(3)]
    # a grid symmetric about x = 0 meshes the mirror-symmetric face symmetrically
    k = int(np.ceil(np.abs(cu[:, 0]).max() / coarse))
    axes[0] = (np.arange(-k, k + 1) + 0.5) * coarse
    m = mesh_sdf(part.field, axes[0], axes[1], axes[2], warp=warp)
    m = refine_faces(m, part.field, _mouth_region(m))
    # the lips are their own primitive with a crisp border snapped onto the vermilion line
    labels = (head.lip_region(m.positions[m.faces].mean(axis=1)) > 0.0).astype(np.int64)
    border = boundary_vertices(m.faces, labels, 0, 1)
    snap_border(m, part.field, border, head.lip_region, max_step=0.0006, iterations=4)
    slit = face.cut_mouth(m)
    labels = labels[slit.kept]
    _orbit_normals(m)
    skin = m.positions
    sided = slit.mask_points(skin)
    skin_jaw = face.jaw_mask(sided)
    skin_up = face.upper_lip(sided)
    # the mouth cavity continues the skin through the slit: one closed surface
    loop = boundary_loop(m.faces)
    bag = mouth.mouth_bag(skin[loop], skin_jaw[loop], skin_up[loop])
    index = np.concatenate([loop, skin.shape[0] + np.arange(bag.positions.shape[0])])
    p = np.concatenate([skin, bag.positions])
    faces = np.concatenate([m.faces, index[bag.faces]])
    # the cavity's normals are the mesh's; the slit's border takes the mesh's too, so the lip
    # edge shades as the rounded edge it is between the outer and the inner lip
    mesh_normals = vertex_normals(p, faces)
    normals = np.concatenate([m.normals, mesh_normals[skin.shape[0] :]])
    normals[loop] = mesh_normals[loop]
    labels = np.concatenate([labels, np.where(bag.lips, 1, 2)])
    jaw = np.concatenate([skin_jaw, bag.jaw])
    up = np.concatenate([skin_up, bag.up])
    mesh = TriMesh(p, normals, faces)
    joints, weights = finalise(_head_weights(p, jaw))
    deltas = {name: face.field_deltas(name, p, jaw, up) for name in face.MORPHS}
    morphs = _morphs(p, faces, deltas)
    shade = np.concatenate([np.full(skin.shape[0], -1.0), bag.shade])
    colors = {0: head_colors(p), 1: lip_colors(p, shade), 2: cavity_colors(p, shade)}
    materials = ("head", "head", "mouth")
    return [Piece("head", "face", mesh, labels, materials, joints, weights, morphs, colors)]


def _orbit_normals(m: TriMesh) -> None:
    """Shade the skin round the eye sockets as if the orbits were closed (in place).

    The lids are laid just under the closed-orbit surface (:func:`tuck_lids`); giving the
    socket's rim the same normals makes the line where the lids dive under the skin vanish.
    """
    closed = head.lid_skin_field()
    near = np.zeros(m.positions.shape[0], dtype=bool)
    for eye in ("leftEye", "rightEye"):
        near |= np.linalg.norm(m.positions - REST[eye], axis=1) < 0.03
    g = gradient(closed, m.positions[near], 1e-4)
    m.normals[near] = g / np.maximum(np.linalg.norm(g, axis=1), 1e-12)[:, None]


def lip_colors(p: FloatArray, shade: FloatArray | None = None) -> FloatArray:
    """Return the lips' vertex colours: darker into the mouth line and at the corners.

    Where ``shade`` (per vertex) is not negative, it replaces the shading (the inner lips,
    which darken into the mouth).
    """
    lips = np.asarray(MATERIALS["lips"].color)
    inner = _ss(0.0, 0.0045, np.abs(p[:, 1] - head.MOUTH_Y))
    corner = _ss(0.6 * head.MOUTH_HALF_WIDTH, head.MOUTH_HALF_WIDTH, np.abs(p[:, 0]))
    s = (0.78 + 0.22 * inner) * (1.0 - 0.12 * corner)
    if shade is not None:
        s = np.where(shade >= 0.0, shade * (1.0 - 0.12 * corner), s)
    col = lips[None, :] * s[:, None]
    col[:, 3] = 1.0
    return np.asarray(col)


CAVITY: tuple[float, float, float, float] = srgb(142, 52, 58)
"""The colour of the mouth's walls (linear RGBA) before the darkening with depth."""
GUMS: tuple[float, float, float, float] = srgb(206, 112, 116)
"""The colour of the gums (linear RGBA)."""
TONGUE: tuple[float, float, float, float] = srgb(196, 100, 104)
"""The colour of the tongue (linear RGBA)."""


def cavity_colors(p: FloatArray, shade: FloatArray) -> FloatArray:
    """Return the cavity's vertex colours: lip red at the inner lips, dark red deeper.

    ``shade`` is each vertex's brightness (the cavity's rings); negative on the skin.
    """
    lips = np.asarray(MATERIALS["lips"].color)
    wall = np.asarray(CAVITY)
    s = np.maximum(shade, 0.0)
    to_wall = _ss(0.5, 0.3, s)[:, None]
    col = (lips * (1.0 - to_wall) + wall * to_wall) * s[:, None]
    col[:, 3] = 1.0
    return np.asarray(col)


def head_colors(p: FloatArray) -> FloatArray:
    """Return the head skin's vertex colours: skin with a faint blush, blending into hair."""
    skin = np.asarray(MATERIALS["skin"].color)
    lips = np.asarray(MATERIALS["lips"].color)
    hair = np.asarray(MATERIALS["hair"].color)
    hair_w = _ss(-0.0015, 0.0035, head.hair_region(p))[:, None]
    d = (np.abs(p) - np.array([0.036, 1.54, 0.055])) / np.array([0.014, 0.012, 0.02])
    blush = np.exp(-np.sum(d**2, axis=1))[:, None]
    base = skin * (1.0 - 0.12 * blush) + lips * 0.12 * blush
    col = base * (1.0 - hair_w) + hair * hair_w
    col[:, 3] = 1.0
    return np.asarray(col)


def _eye_pieces() -> list[Piece]:
    out: list[Piece] = []
    _, skin = head.head_field()
    lid_skin = head.lid_skin_field()
    for side, eye in ((1.0, "leftEye"), (-1.0, "rightEye")):
        parts = eye_parts(REST[eye], side)
        tuck_lids(parts, lid_skin)
        for mat, band in parts.bands:
            n = band.positions.shape[0]
            j, w = finalise(_dense(n, {eye: np.ones(n)}))
            out.append(
                Piece(
                    f"{eye}_{mat}",
                    "body",
                    band,
                    np.zeros(band.faces.shape[0], dtype=np.int64),
                    (mat,),
                    j,
                    w,
                )
            )
        lids = parts.lids
        p = lids.positions
        n = p.shape[0]
        follow = np.where(parts.lid_upper, 0.35, 0.18) * (1.0 - parts.lid_s) ** 2
        j, w = finalise(_dense(n, {eye: follow, "head": 1.0 - follow}))
        centre = REST[eye]
        base = _field_morphs(p, lids.faces, np.zeros(n), face.MORPHS)
        n0 = vertex_normals(p, lids.faces)
        lid_side = "blinkLeft" if side > 0 else "blinkRight"
        morphs = {}
        for name in face.MORPHS:
            frac = face.LID_CLOSE.get(name, 0.0)
            if name in ("blinkLeft", "blinkRight") and name != lid_side:
                frac = 0.0
            lower = face.LOWER_LID.get(name, frac if frac > 0 else 0.0)
            ang = np.where(parts.lid_upper, frac * parts.lid_close, lower * parts.lid_close)
            rotated = face._rot_x(p, centre, ang)
            # a linear morph moves along the chord; push the end point out so the whole
            # chord (every in-between weight) stays outside the eyeball
            bulge = 1.0 / np.cos(np.abs(ang) / 2.0) + np.where(np.abs(ang) > 0, 0.012, 0.0)
            rotated = centre + (rotated - centre) * bulge[:, None]
            d = rotated - p + base[name][0]
            dn = vertex_normals(p + d, lids.faces) - n0
            dn[np.linalg.norm(d, axis=1) < 1e-7] = 0.0
            morphs[name] = (d, dn)
        out.append(
            Piece(
                f"{eye}_lids",
                "face",
                lids,
                np.zeros(lids.faces.shape[0], dtype=np.int64),
                ("head",),
                j,
                w,
                morphs,
                {0: head_colors(p)},
            )
        )
        brow = face.brow_mesh(skin, side)
        bp = brow.positions
        j, w = finalise(_dense(bp.shape[0], {"head": np.ones(bp.shape[0])}))
        out.append(
            Piece(
                f"{eye}_brow",
                "face",
                brow,
                np.zeros(brow.faces.shape[0], dtype=np.int64),
                ("brows",),
                j,
                w,
                _field_morphs(bp, brow.faces, np.zeros(bp.shape[0]), face.MORPHS),
            )
        )
    return out


def _depth_shade(p: FloatArray) -> FloatArray:
    """Brightness of the inside of the mouth by depth: 1 behind the lips, dim at the back."""
    return np.asarray(0.3 + 0.7 * _ss(0.034, 0.062, p[:, 2]))


def _mouth_pieces() -> list[Piece]:
    """Return the teeth with their gums (upper on the head, lower on the jaw) and the tongue."""
    out: list[Piece] = []
    for name in ("upper", "lower"):
        ts = teeth.teeth_set(name)
        m = ts.mesh
        n = m.positions.shape[0]
        share = np.full(n, 1.0 if name == "lower" else 0.0)
        bone = "jaw" if name == "lower" else "head"
        j, w = finalise(_dense(n, {bone: np.ones(n)}))
        # a rigid turn of at most 13°: the normals' change is left out (it barely shows on
        # the small, bright crowns and would add a fifth to the file)
        morphs = {
            nm: (face.jaw_deltas(nm, m.positions, share), np.zeros_like(m.positions))
            for nm in face.MORPHS
        }
        depth = _depth_shade(m.positions)
        # the biting edge is a little translucent, the neck of the crown a little yellow
        edge = 0.86 + 0.14 * _ss(0.0, 0.0025, ts.crown_height)
        enamel = np.stack([edge, edge, edge + 0.06 * (1.0 - edge), np.ones(n)], axis=1)
        enamel[:, :3] *= depth[:, None]
        gums = np.tile(np.asarray(GUMS), (n, 1))
        gums[:, :3] *= depth[:, None]
        out.append(
            Piece(
                f"teeth_{name}",
                "face",
                m,
                ts.gum.astype(np.int64),
                ("teeth", "mouth"),
                j,
                w,
                morphs,
                {0: np.clip(enamel, 0.0, 1.0), 1: gums},
            )
        )
    t = tongue.tongue()
    m = t.mesh
    n = m.positions.shape[0]
    j, w = finalise(_dense(n, {"jaw": np.ones(n)}))
    ones = np.ones(n)
    deltas = {nm: face.jaw_deltas(nm, m.positions, ones) for nm in face.MORPHS}
    for nm in face.TONGUE_MORPHS:
        deltas[nm] = deltas[nm] + tongue.tongue_deltas(nm, t)
    col = np.tile(np.asarray(TONGUE), (n, 1))
    col[:, :3] *= (_depth_shade(m.positions) * (0.62 + 0.38 * _ss(-0.6, 0.8, t.side)))[:, None]
    out.append(
        Piece(
            "tongue",
            "face",
            m,
            np.zeros(m.faces.shape[0], dtype=np.int64),
            ("mouth",),
            j,
            w,
            _morphs(m.positions, m.faces, deltas),
            {0: col},
        )
    )
    return out


def _band_pieces() -> list[Piece]:
    """Collar and hem bands of the sweater."""
    sweater = body.sweater_part()
    out = []
    raw = sweater.field.body  # type: ignore[attr-defined]
    collar = bands.ring_tube(bands.neck_ring(raw, 0.054, (0.0, -0.024), 48), 0.0095, 8, outward=0.0)
    hem_ring = bands.section_ring(raw, 0.937, (0.0, -0.01), 64)
    hem = bands.ring_tube(hem_ring, 0.0088, 8, outward=-0.001)
    for name, m in (("collar", collar), ("hem", hem)):
        dense = labelled_weights(m.positions, sweater.labels, width=0.5)
        j, w = finalise(dense)
        out.append(
            Piece(name, "body", m, np.zeros(m.faces.shape[0], dtype=np.int64), ("sweater",), j, w)
        )
    return out


def build_pieces() -> list[Piece]:
    """Build every piece of the character (deterministic)."""
    pieces: list[Piece] = []
    pieces += _part_piece(body.sweater_part(), 0.019, False, 0.5)
    pieces += _band_pieces()
    pieces += _part_piece(body.trousers_part(), 0.022, False, 0.5)
    pieces += _part_piece(body.shoe_part(), 0.011, True, 0.5)
    pieces += _part_piece(body.hand_part(), 0.0046, True, 0.4)
    pieces += _head_pieces()
    pieces += _eye_pieces()
    pieces += _mouth_pieces()
    return pieces
