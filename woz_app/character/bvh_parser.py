"""Tokenising and parsing of BVH text for :mod:`woz_app.character.bvh` (internal).

Every problem raises :class:`~woz_app.motion.errors.ClipError` as
``"<source>:<line>:<column>: …"`` saying what the grammar expected there; a limit of
:mod:`woz_app.limits` that is exceeded raises :class:`~woz_app.errors.InputLimitError`.
Messages never quote the file's text (a file named ``.bvh`` may hold anything): only joint
names the grammar accepted, sanitised and shortened (:func:`shown`), and the keywords and
channel names of the format itself.

Nothing is allocated from a count the file declares before the data for it has been counted:
``Frames: 300000000`` over two frame lines is refused as truncated, and a count past
``bvh_max_frames``, a skeleton past ``bvh_max_joints`` / ``bvh_max_channels`` joints or
channels, and a duration past ``max_duration_s`` are refused before any frame is read.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from woz_app.errors import InputLimitError
from woz_app.limits import Limits
from woz_app.motion.errors import ClipError
from woz_app.motion.pose import FloatArray

__all__ = [
    "MotionHeader",
    "RawNode",
    "count_frames",
    "limit_error",
    "parse_frames",
    "parse_hierarchy",
    "parse_motion_header",
    "shown",
]

_CHANNELS = {
    "xposition": "Xposition",
    "yposition": "Yposition",
    "zposition": "Zposition",
    "xrotation": "Xrotation",
    "yrotation": "Yrotation",
    "zrotation": "Zrotation",
}
_EXPECTED_CHANNEL = "Xposition, Yposition, Zposition, Xrotation, Yrotation or Zrotation"
_HIERARCHY_WORDS = "ROOT, JOINT, End Site, OFFSET, CHANNELS, '{', '}' or MOTION"
_TOKEN = re.compile(r"[{}]|[^\s{}]+")
_FRAMES_RE = re.compile(r"^\s*frames\s*:?\s*(\S+)\s*$", re.IGNORECASE)
_FRAME_TIME_RE = re.compile(r"^\s*frame\s*time\s*:?\s*(\S+)\s*$", re.IGNORECASE)
_SHOWN_MAX = 40
_UNSAFE = re.compile(r"[^\w .:\-+/|()\[\]#@$~]")
_CHUNK_LINES = 4096  # frame lines converted per numpy call


def shown(name: str) -> str:
    """Return ``name`` quoted for a message: unusual characters replaced, at most 40 long."""
    safe = _UNSAFE.sub("?", name)
    if len(safe) > _SHOWN_MAX:
        safe = safe[: _SHOWN_MAX - 1] + "…"
    return f"'{safe}'"


def limit_error(where: str, what: str, name: str, limits: Limits) -> InputLimitError:
    """Return the error for ``what`` exceeding the limit ``name`` at ``where`` (``file:line``)."""
    return limits.exceeded(f"{where}: {what}", name)


@dataclass
class RawNode:
    """A joint as read from the hierarchy (offset/channels filled in as they come)."""

    name: str
    parent: int
    line: int
    offset: FloatArray | None = None
    channels: tuple[str, ...] | None = None
    end_site: FloatArray | None = None
    root: int = 0


@dataclass(frozen=True)
class MotionHeader:
    """The ``MOTION`` section's header.

    Attributes
    ----------
    frames
        The declared frame count (not yet checked against the data).
    frame_time
        Seconds per frame: finite and positive.
    data_line
        Index in the line list of the first line after ``Frame Time``.
    frames_line
        1-based line of ``Frames:`` (for messages).
    """

    frames: int
    frame_time: float
    data_line: int
    frames_line: int


def _tokens(line: str) -> list[tuple[int, str]]:
    """``(1-based column, token)`` of each word or brace of ``line``."""
    return [(m.start() + 1, m.group()) for m in _TOKEN.finditer(line)]


class _Hierarchy:
    """The state of :func:`parse_hierarchy` while it walks the tokens."""

    def __init__(self, source: str, limits: Limits) -> None:
        self.source = source
        self.limits = limits
        self.nodes: list[RawNode] = []
        self.stack: list[int] = []  # open joints; -2 marks an open End Site
        self.pending: tuple[str, str, int] | None = None  # (kind, name, line) waiting for "{"
        self.n_roots = 0
        self.n_channels = 0

    def fail(self, lineno: int, col: int, msg: str) -> ClipError:
        return ClipError(f"{self.source}:{lineno}:{col}: {msg}")

    def innermost(self) -> RawNode:
        return self.nodes[next(i for i in reversed(self.stack) if i >= 0)]

    def open_brace(self, lineno: int, col: int) -> None:
        if self.pending is None:
            raise self.fail(lineno, col, "unexpected '{'")
        kind, name, line = self.pending
        self.pending = None
        if kind == "End Site":
            self.stack.append(-2)
            return
        if len(self.nodes) >= self.limits.bvh_max_joints:
            raise limit_error(
                f"{self.source}:{line}",
                f"the skeleton has more than {self.limits.bvh_max_joints} joints",
                "bvh_max_joints",
                self.limits,
            )
        if kind == "ROOT":
            self.n_roots += 1
        parent = -1 if kind == "ROOT" else self.stack[-1]
        self.nodes.append(RawNode(name, parent, line, root=self.n_roots - 1))
        self.stack.append(len(self.nodes) - 1)

    def close_brace(self, lineno: int, col: int) -> None:
        if not self.stack:
            raise self.fail(lineno, col, "unmatched '}'")
        top = self.stack.pop()
        if top >= 0:
            node = self.nodes[top]
            if node.offset is None:
                raise self.fail(lineno, col, f"joint {shown(node.name)} has no OFFSET")
            if node.channels is None:
                raise self.fail(lineno, col, f"joint {shown(node.name)} has no CHANNELS")

    def offset(self, toks: list[tuple[int, str]], k: int, lineno: int) -> int:
        col = toks[k][0]
        if not self.stack:
            raise self.fail(lineno, col, "OFFSET outside a joint")
        values = _floats(toks[k + 1 : k + 4], 3, lineno, col, "OFFSET", self.source)
        if np.any(np.abs(values) > self.limits.max_coordinate):
            raise limit_error(
                f"{self.source}:{lineno}:{col}",
                "an OFFSET value is larger in magnitude",
                "max_coordinate",
                self.limits,
            )
        if self.stack[-1] == -2:
            self.innermost().end_site = values
        else:
            self.nodes[self.stack[-1]].offset = values
        return k + 4

    def channels(self, toks: list[tuple[int, str]], k: int, lineno: int) -> int:
        col = toks[k][0]
        if not self.stack or self.stack[-1] == -2:
            raise self.fail(lineno, col, "CHANNELS outside a joint")
        node = self.nodes[self.stack[-1]]
        if node.channels is not None:
            raise self.fail(lineno, col, f"joint {shown(node.name)} has two CHANNELS lines")
        if k + 1 >= len(toks):
            raise self.fail(lineno, col, "CHANNELS without a count")
        count_col, count_text = toks[k + 1]
        if not (count_text.isascii() and count_text.isdigit()) or len(count_text) > 6:
            raise self.fail(lineno, count_col, "the CHANNELS count is not a whole number 0 to 6")
        count = int(count_text)
        names = toks[k + 2 : k + 2 + count]
        if len(names) != count:
            raise self.fail(lineno, col, f"CHANNELS {count} lists {len(names)} channel names")
        out: list[str] = []
        for name_col, name in names:
            norm = _CHANNELS.get(name.lower())
            if norm is None:
                raise self.fail(
                    lineno, name_col, f"unknown channel name (expected {_EXPECTED_CHANNEL})"
                )
            if norm in out:
                raise self.fail(lineno, name_col, f"channel {norm} listed twice")
            out.append(norm)
        self.n_channels += count
        if self.n_channels > self.limits.bvh_max_channels:
            raise limit_error(
                f"{self.source}:{lineno}",
                f"the skeleton has more than {self.limits.bvh_max_channels} channels",
                "bvh_max_channels",
                self.limits,
            )
        node.channels = tuple(out)
        return k + 2 + count


def parse_hierarchy(lines: list[str], source: str, limits: Limits) -> tuple[list[RawNode], int]:
    """Return the nodes of every root and the index of the ``MOTION`` line.

    Raises
    ------
    ClipError
        Malformed hierarchy (line and column of the problem).
    InputLimitError
        More joints than ``bvh_max_joints``, channels than ``bvh_max_channels``, or an
        OFFSET larger than ``max_coordinate``.
    """
    h = _Hierarchy(source, limits)
    seen_header = False
    for idx, raw in enumerate(lines):
        lineno = idx + 1
        toks = _tokens(raw)
        k = 0
        while k < len(toks):
            col, tok = toks[k]
            key = tok.upper()
            if not seen_header:
                if key != "HIERARCHY":
                    raise h.fail(lineno, col, "expected 'HIERARCHY' (is this a BVH file?)")
                seen_header = True
                k += 1
                continue
            if h.pending is not None and tok != "{":
                kind, name, _ = h.pending
                label = kind if not name else f"{kind} {shown(name)}"
                raise h.fail(lineno, col, f"expected '{{' after {label}")
            if key in ("ROOT", "JOINT"):
                rest = toks[k + 1 :]
                cut = next((i for i, (_, t) in enumerate(rest) if t in "{}"), len(rest))
                name = " ".join(t for _, t in rest[:cut])
                if not name:
                    raise h.fail(lineno, col, f"{key} without a name")
                if key == "ROOT" and h.stack:
                    raise h.fail(lineno, col, "ROOT inside another joint (missing '}'?)")
                if key == "JOINT" and (not h.stack or h.stack[-1] == -2):
                    raise h.fail(lineno, col, f"JOINT {shown(name)} outside a joint")
                h.pending = (key, name, lineno)
                k += 1 + cut
            elif key == "END":
                if not h.stack or h.stack[-1] == -2:
                    raise h.fail(lineno, col, "End Site outside a joint")
                h.pending = ("End Site", "", lineno)
                k += 2 if k + 1 < len(toks) and toks[k + 1][1].upper() == "SITE" else 1
            elif tok == "{":
                h.open_brace(lineno, col)
                k += 1
            elif tok == "}":
                h.close_brace(lineno, col)
                k += 1
            elif key == "OFFSET":
                k = h.offset(toks, k, lineno)
            elif key == "CHANNELS":
                k = h.channels(toks, k, lineno)
            elif key == "MOTION":
                if not h.nodes:
                    raise h.fail(lineno, col, "MOTION before any ROOT")
                if h.stack:
                    inner = shown(h.innermost().name)
                    raise h.fail(lineno, col, f"MOTION inside joint {inner} (missing '}}')")
                if k + 1 < len(toks):
                    raise h.fail(lineno, toks[k + 1][0], "unexpected text after MOTION")
                return h.nodes, idx
            else:
                raise h.fail(
                    lineno, col, f"unexpected word in HIERARCHY (expected {_HIERARCHY_WORDS})"
                )
    if not seen_header:
        raise ClipError(f"{source}: empty file (expected 'HIERARCHY')")
    raise ClipError(f"{source}:{len(lines)}: file ends before 'MOTION'")


def _floats(
    toks: list[tuple[int, str]], n: int, lineno: int, col: int, what: str, source: str
) -> FloatArray:
    if len(toks) < n:
        raise ClipError(f"{source}:{lineno}:{col}: {what} needs {n} numbers, got {len(toks)}")
    out = np.empty(n)
    for i, (tok_col, tok) in enumerate(toks[:n]):
        value = _number(tok)
        if value is None:
            raise ClipError(
                f"{source}:{lineno}:{tok_col}: {what} value {i + 1} is not a finite number"
            )
        out[i] = value
    return out


def _number(tok: str) -> float | None:
    """``tok`` as a finite float, else ``None``; the same rule numpy's conversion applies."""
    try:
        value = float(np.array(tok, dtype=np.float64))
    except ValueError:
        return None
    return value if math.isfinite(value) else None


def parse_motion_header(lines: list[str], motion: int, source: str, limits: Limits) -> MotionHeader:
    """Read ``Frames: N`` and ``Frame Time: seconds`` after the ``MOTION`` line.

    Raises
    ------
    ClipError
        Missing or malformed lines; a frame time that is not a finite positive number.
    InputLimitError
        More frames than ``bvh_max_frames``, or a duration ``(N − 1) · dt`` (or ``dt``)
        longer than ``max_duration_s``.
    """
    rest: list[tuple[int, str]] = []
    for i in range(motion + 1, len(lines)):
        if s := lines[i].strip():
            rest.append((i, s))
            if len(rest) == 2:
                break
    if len(rest) < 1:
        raise ClipError(f"{source}:{motion + 1}: MOTION without 'Frames:'")
    i, s = rest[0]
    frames_line = i + 1
    m = _FRAMES_RE.match(s)
    if m is None:
        raise ClipError(f"{source}:{frames_line}: expected 'Frames: N' (the frame count)")
    text = m.group(1)
    if not (text.isascii() and text.isdigit()):
        raise ClipError(f"{source}:{frames_line}: the frame count is not a whole number >= 0")
    if len(text) > 18 or int(text) > limits.bvh_max_frames:
        declared = f"'Frames: {text}'" if len(text) <= 18 else f"a {len(text)}-digit frame count"
        raise limit_error(
            f"{source}:{frames_line}", f"{declared} declares more frames", "bvh_max_frames", limits
        )
    count = int(text)
    if len(rest) < 2:
        raise ClipError(f"{source}:{frames_line}: 'Frames:' without 'Frame Time:'")
    i, s = rest[1]
    m = _FRAME_TIME_RE.match(s)
    if m is None:
        raise ClipError(f"{source}:{i + 1}: expected 'Frame Time: seconds'")
    dt = _number(m.group(1))
    if dt is None:
        raise ClipError(f"{source}:{i + 1}: the frame time is not a finite number")
    if dt <= 0:
        raise ClipError(f"{source}:{i + 1}: the frame time must be positive")
    if dt > limits.max_duration_s or max(count - 1, 0) * dt > limits.max_duration_s:
        raise limit_error(
            f"{source}:{i + 1}",
            f"{count} frames of {dt:g} s last {max(count - 1, 0) * dt:g} s",
            "max_duration_s",
            limits,
        )
    return MotionHeader(count, dt, i + 1, frames_line)


def count_frames(lines: list[str], header: MotionHeader, width: int, source: str) -> int:
    """Return how many whole frames of ``width`` values the data lines hold; nothing allocated.

    The values are one stream: a frame may wrap over lines as long as the total is a whole
    number of frames.  Without channels (``width`` 0) each line after the header, blank or
    not, is a frame.

    Raises
    ------
    ClipError
        Fewer frames than ``Frames:`` declares (truncated), or a line of the wrong width when
        the values do not make whole frames.
    """
    start, count = header.data_line, header.frames
    block = lines[start:]
    if width == 0:
        for i, raw in enumerate(block):
            if raw.strip():
                raise ClipError(f"{source}:{start + i + 1}: frame data, but no joint has CHANNELS")
        present = len(block)
    else:
        counts = [len(raw.split()) for raw in block]
        total = sum(counts)
        if total % width:
            frame = 0
            for i, n in enumerate(counts):
                if n and n != width:
                    raise ClipError(
                        f"{source}:{start + i + 1}: frame {frame + 1} has {n} values, "
                        f"expected {width} (one per channel)"
                    )
                frame += 1 if n else 0
        present = total // width
    if present < count:
        raise ClipError(
            f"{source}:{start + len(block)}: motion data truncated: 'Frames: {count}' but data "
            f"for only {present} frames"
        )
    return present


def parse_frames(lines: list[str], header: MotionHeader, width: int, source: str) -> FloatArray:
    """Return the ``(frames, width)`` values of the first ``header.frames`` frames.

    Call :func:`count_frames` first: it checks that the data is there.  Every value, those of
    extra frames too, must be a finite number.

    Raises
    ------
    ClipError
        A value that is not a finite number, naming its line and column.
    """
    start, count = header.data_line, header.frames
    if width == 0:
        return np.zeros((count, 0))
    block = lines[start:]
    needed = count * width
    out = np.empty(needed)
    done = 0
    for first in range(0, len(block), _CHUNK_LINES):
        values = _chunk_values(block[first : first + _CHUNK_LINES], start + first, source)
        take = min(values.size, needed - done)
        out[done : done + take] = values[:take]
        done += take
    return out.reshape(count, width)


def _chunk_values(chunk: list[str], first_line: int, source: str) -> FloatArray:
    """Convert the values of some frame lines; a bad one is located by line and column."""
    try:
        values = np.array(" ".join(chunk).split(), dtype=np.float64)
    except ValueError:
        values = None
    if values is not None and bool(np.all(np.isfinite(values))):
        return values
    for i, raw in enumerate(chunk):
        for col, tok in _tokens(raw):
            if _number(tok) is None:
                raise ClipError(
                    f"{source}:{first_line + i + 1}:{col}: a frame value is not a finite number"
                )
    raise AssertionError("a bad value was not located")  # pragma: no cover
