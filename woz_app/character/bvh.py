"""Biovision Hierarchy (BVH) motion capture files: a hand-written, vectorised parser.

There is no well-kept BVH library on PyPI (the packages there are small, unmaintained and
either slow on real mocap or wrong about channel orders), so this module parses the format
itself, following ``reference/formats.md`` §3:

* A UTF-8 byte-order mark is skipped.
* ``HIERARCHY``, ``ROOT``/``JOINT name { OFFSET x y z  CHANNELS n … }`` and ``End Site``;
  braces may stand on their own lines or after a name; TABs, CRLF and trailing whitespace are
  accepted; a joint name is the rest of its line, so ``mixamorig:Hips`` (colons) and names
  with spaces stay whole.
* Channel names are matched case-insensitively and read **per joint, in the listed order**:
  rotations may come before positions and non-root joints may have position channels.
* Several ``ROOT`` hierarchies: the first is kept, the others are skipped (a warning is logged
  and kept in :attr:`BvhFile.warnings`); their columns are dropped from the frame data.
* ``MOTION``, ``Frames: N`` and ``Frame Time: dt`` (space or TAB, any case); ``dt`` keeps the
  full double precision of the text (``0.0417083750417``).
* Frame data is parsed in vectorised chunks; a truncated or malformed block raises
  :class:`~woz_app.motion.errors.ClipError` naming the file, line and column (never quoting
  the file's text).

Hostile files: the file is read with :func:`woz_app.safe_files.read_bytes` (regular files of
at most ``max_motion_mb``), and the declared frame count is checked against the data actually
present and against the limits of :mod:`woz_app.limits` (``bvh_max_frames``,
``bvh_max_joints``, ``bvh_max_channels``, ``max_duration_s``, ``max_coordinate`` for OFFSETs
and position channels, ``max_array_mb`` for the decoded rotations) before anything is
allocated; those raise :class:`~woz_app.errors.InputLimitError`.

Conventions
-----------
* Angles are degrees.  The Euler convention is **intrinsic rotations in the listed order**:
  ``Zrotation Xrotation Yrotation`` gives ``R = Rz(z) · Rx(x) · Ry(y)`` (column vectors), the same
  as ``Rotation.from_euler("ZXY", [z, x, y], degrees=True)``.
* Local transform of a joint = ``T(t) · R`` where ``t`` is its OFFSET plus its position
  channels.  Readers disagree whether position channels *replace* or *add to* the OFFSET; this
  parser decides per joint and axis: a channel whose median value is closer to the OFFSET than to
  zero is taken as absolute (replacing it), otherwise as a displacement added to it.  For the
  usual root with OFFSET 0 both readings agree.
* Frame ``i`` is at ``t = i · dt``, so the **duration is ``(N − 1) · dt``** (the time of the last
  frame; a one-frame file has duration 0).
* The rest pose is the zero-angle pose (every rotation channel 0, position channels at OFFSET).

Conversion to a :class:`~woz_app.motion.clip.ClipData` on the humanoid channels is
:func:`woz_app.character.bvh_clip.bvh_to_clip`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from woz_app.character.bvh_parser import (
    MotionHeader,
    RawNode,
    count_frames,
    limit_error,
    parse_frames,
    parse_hierarchy,
    parse_motion_header,
    shown,
)
from woz_app.errors import InputFileError
from woz_app.limits import Limits, current_limits
from woz_app.motion import quat
from woz_app.motion.errors import ClipError
from woz_app.motion.pose import FloatArray
from woz_app.safe_files import read_bytes

__all__ = ["BvhFile", "BvhJoint", "load_bvh", "parse_bvh"]

_log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class BvhJoint:
    """One joint of a BVH hierarchy.

    Attributes
    ----------
    name
        The joint name exactly as written (colons and inner spaces kept).
    parent
        Index of the parent joint, ``-1`` for the root.
    offset
        ``(3,)`` position relative to the parent at rest, file units.
    channels
        Channel names in file order, normalised to ``Xposition`` … ``Zrotation``.
    end_site
        ``(3,)`` OFFSET of the joint's ``End Site`` (the tip of a leaf bone) or ``None``.
    line
        1-based line of the ``ROOT``/``JOINT`` keyword.
    """

    name: str
    parent: int
    offset: FloatArray
    channels: tuple[str, ...]
    end_site: FloatArray | None
    line: int

    @property
    def rotation_order(self) -> str:
        """The rotation axes in listed order, e.g. ``"ZXY"`` (empty when the joint has none)."""
        return "".join(c[0] for c in self.channels if c.endswith("rotation"))


@dataclass(frozen=True, eq=False)
class BvhFile:
    """A parsed BVH file: the first root's hierarchy and its frame data.

    Attributes
    ----------
    source
        The file path, or ``"<string>"`` for parsed text; used in messages.
    joints
        The joints depth-first (parents before children), as in the file.
    frame_time
        Seconds per frame (``Frame Time``), full precision.
    frames
        ``(n_frames, n_channels)`` channel values (degrees and file units), the columns of the
        kept joints in file order.
    channel_start
        Column in :attr:`frames` of each joint's first channel.
    warnings
        Problems that did not stop the parse (extra roots, extra frame lines).
    """

    source: str
    joints: tuple[BvhJoint, ...]
    frame_time: float
    frames: FloatArray
    channel_start: tuple[int, ...]
    warnings: tuple[str, ...] = ()

    # ------------------------------------------------------------------ structure
    @property
    def names(self) -> tuple[str, ...]:
        """Joint names in hierarchy order."""
        return tuple(j.name for j in self.joints)

    @property
    def parents(self) -> tuple[int, ...]:
        """Parent index of each joint (``-1`` for the root)."""
        return tuple(j.parent for j in self.joints)

    @property
    def offsets(self) -> FloatArray:
        """``(n_joints, 3)`` rest offsets in file units."""
        return np.array([j.offset for j in self.joints], dtype=np.float64).reshape(-1, 3)

    @property
    def n_joints(self) -> int:
        """Number of joints (End Sites are not joints)."""
        return len(self.joints)

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return int(self.frames.shape[0])

    @property
    def duration(self) -> float:
        """``(n_frames − 1) · frame_time`` seconds: the time of the last frame."""
        return max(self.n_frames - 1, 0) * self.frame_time

    @property
    def times(self) -> FloatArray:
        """``(n_frames,)`` frame times ``i · frame_time`` in seconds."""
        return np.arange(self.n_frames, dtype=np.float64) * self.frame_time

    def index(self, name: str) -> int:
        """Index of the joint called ``name``; raises :class:`ClipError` when absent."""
        for i, joint in enumerate(self.joints):
            if joint.name == name:
                return i
        raise ClipError(f"{self.source}: no joint named '{name}'")

    # ------------------------------------------------------------------ channels
    def channel(self, joint: int, name: str) -> FloatArray | None:
        """``(n_frames,)`` values of one channel of a joint, or ``None`` if it has none."""
        chans = self.joints[joint].channels
        if name not in chans:
            return None
        col = self.channel_start[joint] + chans.index(name)
        return np.asarray(self.frames[:, col], dtype=np.float64)

    def local_rotations(self) -> FloatArray:
        """``(n_frames, n_joints, 4)`` local joint rotations ``(x, y, z, w)``.

        Each is the product of the joint's rotation channels in listed order (intrinsic).
        """
        n = self.n_frames
        out = np.zeros((n, self.n_joints, 4))
        out[..., 3] = 1.0
        for j, joint in enumerate(self.joints):
            for k, chan in enumerate(joint.channels):
                if not chan.endswith("rotation"):
                    continue
                half = np.radians(self.frames[:, self.channel_start[j] + k]) * 0.5
                step = np.zeros((n, 4))
                step[:, "XYZ".index(chan[0])] = np.sin(half)
                step[:, 3] = np.cos(half)
                out[:, j] = quat.mul(out[:, j], step)
        return out

    def local_translations(self) -> FloatArray:
        """``(n_frames, n_joints, 3)`` local translations (OFFSET with position channels)."""
        n = self.n_frames
        out = np.broadcast_to(self.offsets, (n, self.n_joints, 3)).copy()
        for j, joint in enumerate(self.joints):
            for axis, comp in enumerate("XYZ"):
                values = self.channel(j, f"{comp}position")
                if values is None or values.size == 0:
                    continue
                off = joint.offset[axis]
                median = float(np.median(values))
                absolute = off != 0.0 and abs(median - off) < abs(median)
                out[:, j, axis] = values if absolute else off + values
        return out

    def forward_kinematics(
        self, rotations: FloatArray | None = None, translations: FloatArray | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """Global joint rotations and positions per frame, in the file's space and units.

        Parameters
        ----------
        rotations, translations
            Local ``(n, n_joints, 4)`` and ``(n, n_joints, 3)``; default the file's frames.

        Returns
        -------
        tuple
            ``(n, n_joints, 4)`` global quaternions and ``(n, n_joints, 3)`` global positions.
        """
        rot = self.local_rotations() if rotations is None else rotations
        tra = self.local_translations() if translations is None else translations
        g_rot = np.zeros_like(rot)
        g_pos = np.zeros_like(tra)
        for j, joint in enumerate(self.joints):
            p = joint.parent
            if p < 0:
                g_rot[:, j] = rot[:, j]
                g_pos[:, j] = tra[:, j]
                continue
            g_rot[:, j] = quat.mul(g_rot[:, p], rot[:, j])
            g_pos[:, j] = g_pos[:, p] + np.einsum(
                "nij,nj->ni", quat.to_matrix(g_rot[:, p]), tra[:, j]
            )
        return g_rot, g_pos

    def rest_positions(self) -> FloatArray:
        """``(n_joints, 3)`` joint positions in the zero-angle rest pose (root at its OFFSET)."""
        pos = np.zeros((self.n_joints, 3))
        for j, joint in enumerate(self.joints):
            pos[j] = joint.offset if joint.parent < 0 else pos[joint.parent] + joint.offset
        return pos

    def rest_end_sites(self) -> FloatArray:
        """``(k, 3)`` End Site positions in the rest pose (one per leaf that has one)."""
        rest = self.rest_positions()
        sites = [
            rest[j] + jt.end_site for j, jt in enumerate(self.joints) if jt.end_site is not None
        ]
        return np.array(sites, dtype=np.float64).reshape(-1, 3)


# ---------------------------------------------------------------------- parsing


def load_bvh(path: str | Path, *, limits: Limits | None = None) -> BvhFile:
    """Read and parse a BVH file (a regular file of at most ``max_motion_mb``).

    Text is UTF-8 (a byte-order mark is skipped); a file that is not valid UTF-8 is read as
    Latin-1, as old exporters wrote it.

    Raises
    ------
    ClipError
        When the file cannot be read or is malformed; the message names the file and line,
        and never quotes the file's content.
    InputLimitError
        The file, or a count it declares, is past a limit of :mod:`woz_app.limits`.
    """
    p = Path(path)
    lim = limits if limits is not None else current_limits()
    try:
        data = read_bytes(p, "max_motion_mb", what="BVH file", limits=lim)
    except InputFileError as exc:
        raise ClipError(str(exc)) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    return parse_bvh(text, source=str(p), limits=lim)


def parse_bvh(text: str, source: str = "<string>", *, limits: Limits | None = None) -> BvhFile:
    """Parse BVH text (see the module docstring for what is accepted).

    The frame data is checked against what the header declares before it is allocated, and
    against the limits ``bvh_max_frames``, ``bvh_max_joints``, ``bvh_max_channels``,
    ``max_duration_s``, ``max_coordinate`` and ``max_array_mb`` (the ``(frames, joints, 4)``
    rotations a conversion builds).

    Raises
    ------
    ClipError
        ``"<source>:<line>[:<column>]: <problem>"`` for malformed input.
    InputLimitError
        Past a limit (the message names it and how to raise it).
    """
    lim = limits if limits is not None else current_limits()
    lines = text.removeprefix("\ufeff").splitlines()
    nodes, motion_line = parse_hierarchy(lines, source, lim)
    header = parse_motion_header(lines, motion_line, source, lim)
    widths = [len(n.channels or ()) for n in nodes]
    total = sum(widths)
    present = count_frames(lines, header, total, source)
    n_kept = sum(1 for n in nodes if n.root == 0)
    decoded = header.frames * max(n_kept, 1) * 4 * 8
    if decoded > lim.bytes_limit("max_array_mb"):
        raise limit_error(
            f"{source}:{header.frames_line}",
            f"{header.frames} frames of {n_kept} joints decode to "
            f"{decoded / (1024 * 1024):.0f} MiB of rotations",
            "max_array_mb",
            lim,
        )
    frames = parse_frames(lines, header, total, source)
    frame_count = header.frames
    _check_positions(nodes, frames, source, header, lim)

    warnings: list[str] = []
    n_roots = 1 + max(n.root for n in nodes)
    if n_roots > 1:
        msg = f"{source}: {n_roots} ROOT hierarchies; using the first ({shown(nodes[0].name)})"
        _log.warning(msg)
        warnings.append(msg)
    extra = present - frame_count
    if total and extra > 0:
        msg = f"{source}: {extra} frame lines beyond 'Frames: {frame_count}' ignored"
        _log.warning(msg)
        warnings.append(msg)

    starts = np.concatenate([[0], np.cumsum(widths)]).astype(int)
    keep = [i for i, n in enumerate(nodes) if n.root == 0]
    columns = np.concatenate(
        [np.arange(starts[i], starts[i + 1]) for i in keep] + [np.zeros(0, dtype=int)]
    )
    joints: list[BvhJoint] = []
    channel_start: list[int] = []
    col = 0
    for i in keep:
        node = nodes[i]
        assert node.offset is not None
        joints.append(
            BvhJoint(
                name=node.name,
                parent=node.parent,
                offset=node.offset,
                channels=node.channels or (),
                end_site=node.end_site,
                line=node.line,
            )
        )
        channel_start.append(col)
        col += widths[i]
    return BvhFile(
        source=source,
        joints=tuple(joints),
        frame_time=header.frame_time,
        frames=np.ascontiguousarray(frames[:, columns]),
        channel_start=tuple(channel_start),
        warnings=tuple(warnings),
    )


def _check_positions(
    nodes: list[RawNode], frames: FloatArray, source: str, header: MotionHeader, lim: Limits
) -> None:
    """Refuse position channel values larger in magnitude than ``max_coordinate``."""
    col = 0
    for node in nodes:
        for chan in node.channels or ():
            if chan.endswith("position") and frames.shape[0]:
                values = frames[:, col]
                if float(np.max(np.abs(values))) > lim.max_coordinate:
                    frame = int(np.argmax(np.abs(values) > lim.max_coordinate))
                    raise limit_error(
                        f"{source}:{header.frames_line}",
                        f"frame {frame + 1}: the {chan} of joint {shown(node.name)} is larger "
                        "in magnitude",
                        "max_coordinate",
                        lim,
                    )
            col += 1
