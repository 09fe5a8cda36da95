"""glTF animation sampler evaluation (formats.md §1.4, glTF Appendix C) on the file's own nodes.

:func:`sample_channel` evaluates one channel at a time (clamped to its key range: STEP, LINEAR
with shortest-path slerp for rotations, CUBICSPLINE Hermite with normalised rotations).
:func:`animated_state` evaluates a whole animation into node-local TRS and morph weights per
mesh node: this plays a file's clip on its own skeleton (``inspect --clip``) without going
through the humanoid Pose; the clip retargeter turns the same raw data into ``ClipData``.
"""

from __future__ import annotations

import numpy as np

from woz_app.character.model import AnimationChannel, Character
from woz_app.character.skeleton import LocalTRS
from woz_app.motion import quat
from woz_app.motion.arrays import FloatArray

__all__ = ["animated_state", "sample_channel"]


def sample_channel(channel: AnimationChannel, t: float) -> FloatArray:
    """Return the channel's value at ``t`` seconds, shape ``(m,)``.

    Before the first key and after the last the end values hold; at a key time the key's value
    is returned as it is.  Rotations come back as unit quaternions ``(x, y, z, w)``.
    """
    times = channel.times
    cubic = channel.interpolation == "CUBICSPLINE"
    values = channel.values[:, 1] if cubic else channel.values
    rotation = channel.path == "rotation"
    k_last = times.size - 1
    if t <= times[0] or k_last == 0:
        out = values[0]
    elif t >= times[k_last]:
        out = values[k_last]
    else:
        k = int(np.searchsorted(times, t, side="right")) - 1
        t0, t1 = float(times[k]), float(times[k + 1])
        td = t1 - t0
        if t == t0 or td <= 0.0:
            out = values[k]
        elif channel.interpolation == "STEP":
            out = values[k]
        else:
            u = (t - t0) / td
            if not cubic:
                if rotation:
                    return quat.normalize(quat.slerp(values[k], values[k + 1], u))
                out = (1.0 - u) * values[k] + u * values[k + 1]
            else:
                v0, b0 = channel.values[k, 1], channel.values[k, 2]
                v1, a1 = channel.values[k + 1, 1], channel.values[k + 1, 0]
                u2, u3 = u * u, u * u * u
                out = (
                    (2 * u3 - 3 * u2 + 1) * v0
                    + td * (u3 - 2 * u2 + u) * b0
                    + (-2 * u3 + 3 * u2) * v1
                    + td * (u3 - u2) * a1
                )
    res = np.array(out, dtype=np.float64)
    if rotation:
        res = quat.normalize(res)
    return res


def animated_state(
    character: Character, animation_name: str, t: float
) -> tuple[LocalTRS, dict[int, FloatArray]]:
    """Evaluate a file animation at ``t`` seconds on the character's own nodes.

    Returns
    -------
    local
        Node-local TRS: the rest values with every animated channel replaced.
    weights
        Mesh node index (into ``character.meshes``) → ``(n_targets,)`` morph weights, for
        meshes with an animated ``weights`` channel.

    Raises
    ------
    KeyError
        No animation has that name.
    """
    anim = character.animation(animation_name)
    if anim is None:
        raise KeyError(animation_name)
    local = character.skeleton.rest.copy()
    by_node = {m.node: i for i, m in enumerate(character.meshes)}
    weights: dict[int, FloatArray] = {}
    for ch in anim.channels:
        v = sample_channel(ch, t)
        if ch.path == "translation":
            local.translations[ch.node] = v[:3]
        elif ch.path == "rotation":
            local.rotations[ch.node] = v[:4]
        elif ch.path == "scale":
            local.scales[ch.node] = v[:3]
        elif ch.path == "weights" and ch.node in by_node:
            mi = by_node[ch.node]
            n = len(character.meshes[mi].target_names)
            w = np.zeros(n)
            w[: min(n, v.size)] = v[:n]
            weights[mi] = w
    return local, weights
