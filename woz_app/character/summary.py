"""What ``woz-app inspect`` reports about a model: :func:`summarise` (DESIGN §4, Contract).

The summary is ``{"joints", "humanoid", "morphs", "clips", "vertices", "bounds"}``:

* ``joints``: skin joint names in skin order; with several skins, the first skin's joints then
  the new joints of each further skin in its order; then humanoid-mapped nodes that no skin
  lists (a VRM without a skin), in humanoid bone order;
* ``humanoid``: VRM bone → joint (node) name;
* ``morphs``: expression names (VRM; presets first) followed by morph target names;
* ``clips``: the file's own animations, name → duration in seconds, then the clips a
  ``character.toml`` lists (loaded through :mod:`woz_app.character.clip_files`; a name the
  file also uses is replaced by the listed clip);
* ``vertices``: total vertex count over every drawn primitive;
* ``bounds``: ``[[min xyz], [max xyz]]`` of the skinned and morphed vertices in the file's own
  scene space (no VRM 0.x turn, no unit change), at ``clip``/``time`` if given, else at rest
  (default morph weights); ``None`` for no vertices.  A file animation is played on the file's
  own nodes (glTF samplers, no retargeting); a ``character.toml`` clip goes through the Pose
  path (``Keyframes`` → rest-relative rotations → skinning) and its root channels place the
  character (``T(root_position) · R(root_rotation)``) before the file-space transform.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from woz_app.character.animation import animated_state
from woz_app.character.deform import Deformer
from woz_app.character.errors import CharacterError
from woz_app.character.model import Character
from woz_app.motion import quat
from woz_app.motion.arrays import FloatArray

__all__ = ["clip_durations", "deformed_vertices", "joint_list", "summarise"]


def deformed_vertices(
    character: Character,
    clip: str | None = None,
    time: float = 0.0,
    deformer: Deformer | None = None,
) -> FloatArray:
    """Return ``(n, 3)`` skinned+morphed vertices in the file's scene space.

    Raises
    ------
    CharacterError
        ``clip`` names no animation of the file (the message lists the clips).
    """
    d = deformer or Deformer(character)
    skel = character.skeleton
    listed = character.settings.get("clips", {})
    if clip is not None and clip in listed:
        from woz_app.motion.keyframes import Keyframes

        pose = Keyframes(_listed_clip(character, clip)).sample(time)
        pos, _ = d.deform_pose(pose)
        world = np.eye(4)
        world[:3, :3] = quat.to_matrix(np.asarray(pose.root_rotation, dtype=np.float64))
        world[:3, 3] = pose.root_position
        m = character.file_from_character @ world
        return np.asarray(pos.astype(np.float64) @ m[:3, :3].T + m[:3, 3], dtype=np.float64)
    if clip is None:
        globals_ = skel.global_matrices(skel.rest)
        weights = d.default_weights
    else:
        try:
            local, mesh_weights = animated_state(character, clip, time)
        except KeyError:
            names = ", ".join(dict.fromkeys((*character.clips, *listed))) or "none"
            raise CharacterError(f"no clip named {clip!r} (clips: {names})") from None
        globals_ = skel.global_matrices(local)
        weights = d.default_weights.copy()
        for mi, w in mesh_weights.items():
            for ti, value in enumerate(w):
                weights[d.target_ids[(mi, ti)]] = value
    pos, _ = d.deform(globals_, weights)
    back = character.file_from_character
    p64 = pos.astype(np.float64)
    return np.asarray(p64 @ back[:3, :3].T + back[:3, 3], dtype=np.float64)


def _listed_clip(character: Character, name: str) -> Any:
    from woz_app.character.clip_files import load_character_clip
    from woz_app.errors import WozError

    src = character.settings["clips"][name]
    try:
        return load_character_clip(character, name)  # with its [clips] options
    except (WozError, OSError) as exc:
        where = "" if str(src) in str(exc) else f" ({src})"  # the message may name it already
        raise CharacterError(f"clip {name!r}{where}: {exc}") from exc


def clip_durations(character: Character) -> dict[str, float]:
    """Return clip name → duration (s): the file's animations, then ``character.toml`` clips."""
    out = {k: float(v) for k, v in character.clips.items()}
    for name in character.settings.get("clips", {}):
        out[name] = float(_listed_clip(character, name).duration)
    return out


def joint_list(character: Character) -> list[str]:
    """Return the ``joints`` list of the summary (see the module notes)."""
    skel = character.skeleton
    nodes = list(skel.joints)
    seen = set(nodes)
    for node in skel.humanoid.values():
        if node not in seen:
            seen.add(node)
            nodes.append(node)
    return [skel.names[i] for i in nodes]


def summarise(character: Character, clip: str | None = None, time: float = 0.0) -> dict[str, Any]:
    """Return the inspect summary of a character (see the module notes).

    Every number in it is finite, so it always prints as valid JSON.

    Raises
    ------
    CharacterError
        No such clip, ``time`` is not finite, or the pose gives non-finite vertices (scales
        animated so far that they overflow).
    """
    if not np.isfinite(time):
        raise CharacterError(f"{character.path}: the clip time must be a finite number")
    verts = deformed_vertices(character, clip, time)
    if verts.size and not np.all(np.isfinite(verts)):
        at = f" at clip '{clip}' time {time:g} s" if clip is not None else ""
        raise CharacterError(
            f"{character.path}: the skinned and morphed vertices{at} are not finite numbers"
        )
    durations = clip_durations(character)
    if not all(np.isfinite(d) for d in durations.values()):
        raise CharacterError(f"{character.path}: a clip has a non-finite duration")
    bounds = (
        [[float(x) for x in verts.min(axis=0)], [float(x) for x in verts.max(axis=0)]]
        if verts.size
        else None
    )
    return {
        "joints": joint_list(character),
        "humanoid": character.humanoid,
        "morphs": list(character.morph_names),
        "clips": durations,
        "vertices": int(character.n_vertices),
        "bounds": bounds,
    }
