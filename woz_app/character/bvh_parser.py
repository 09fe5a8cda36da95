"""Tokenising and parsing of BVH text for :mod:`woz_app.character.bvh` (internal).

Every problem raises :class:`~woz_app.motion.errors.ClipError` as ``"<source>:<line>: …"``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from woz_app.motion.errors import ClipError
from woz_app.motion.pose import FloatArray

__all__ = ["RawNode", "parse_frames", "parse_hierarchy", "parse_motion_header"]

_CHANNELS = {
    "xposition": "Xposition",
    "yposition": "Yposition",
    "zposition": "Zposition",
    "xrotation": "Xrotation",
    "yrotation": "Yrotation",
    "zrotation": "Zrotation",
}
_FRAMES_RE = re.compile(r"^\s*frames\s*:?\s*(\S+)\s*$", re.IGNORECASE)
_FRAME_TIME_RE = re.compile(r"^\s*frame\s*time\s*:?\s*(\S+)\s*$", re.IGNORECASE)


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


def _tokens(line: str) -> list[str]:
    return line.replace("{", " { ").replace("}", " } ").split()


def parse_hierarchy(lines: list[str], source: str) -> tuple[list[RawNode], int]:
    """Return the nodes of every root and the index of the ``MOTION`` line."""
    nodes: list[RawNode] = []
    stack: list[int] = []  # open joints; -2 marks an open End Site
    pending: tuple[str, str, int] | None = None  # (kind, name, line) waiting for "{"
    seen_header = False
    n_roots = 0

    def fail(lineno: int, msg: str) -> ClipError:
        return ClipError(f"{source}:{lineno}: {msg}")

    for idx, raw in enumerate(lines):
        lineno = idx + 1
        toks = _tokens(raw)
        k = 0
        while k < len(toks):
            tok = toks[k]
            key = tok.upper()
            if not seen_header:
                if key != "HIERARCHY":
                    raise fail(lineno, f"expected 'HIERARCHY', found '{tok}' (is this a BVH file?)")
                seen_header = True
                k += 1
                continue
            if pending is not None and tok != "{":
                raise fail(
                    lineno, f"expected '{{' after {pending[0]} '{pending[1]}', found '{tok}'"
                )
            if key in ("ROOT", "JOINT"):
                rest = toks[k + 1 :]
                cut = next((i for i, t in enumerate(rest) if t in "{}"), len(rest))
                name = " ".join(rest[:cut])
                if not name:
                    raise fail(lineno, f"{key} without a name")
                if key == "ROOT" and stack:
                    raise fail(lineno, "ROOT inside another joint (missing '}'?)")
                if key == "JOINT" and (not stack or stack[-1] == -2):
                    raise fail(lineno, f"JOINT '{name}' outside a joint")
                pending = (key, name, lineno)
                k += 1 + cut
            elif key == "END":
                if not stack or stack[-1] == -2:
                    raise fail(lineno, "End Site outside a joint")
                pending = ("End Site", "", lineno)
                k += 2 if k + 1 < len(toks) and toks[k + 1].upper() == "SITE" else 1
            elif tok == "{":
                if pending is None:
                    raise fail(lineno, "unexpected '{'")
                kind, name, line = pending
                pending = None
                if kind == "End Site":
                    stack.append(-2)
                else:
                    if kind == "ROOT":
                        n_roots += 1
                    parent = -1 if kind == "ROOT" else stack[-1]
                    nodes.append(RawNode(name, parent, line, root=n_roots - 1))
                    stack.append(len(nodes) - 1)
                k += 1
            elif tok == "}":
                if not stack:
                    raise fail(lineno, "unmatched '}'")
                top = stack.pop()
                if top >= 0:
                    node = nodes[top]
                    if node.offset is None:
                        raise fail(lineno, f"joint '{node.name}' has no OFFSET")
                    if node.channels is None:
                        raise fail(lineno, f"joint '{node.name}' has no CHANNELS")
                k += 1
            elif key == "OFFSET":
                if not stack:
                    raise fail(lineno, "OFFSET outside a joint")
                values = _floats(toks[k + 1 : k + 4], 3, lineno, "OFFSET", source)
                if stack[-1] == -2:
                    owner = nodes[_innermost_joint(stack)]
                    owner.end_site = values
                else:
                    nodes[stack[-1]].offset = values
                k += 4
            elif key == "CHANNELS":
                if not stack or stack[-1] == -2:
                    raise fail(lineno, "CHANNELS outside a joint")
                k = _read_channels(toks, k, lineno, nodes[stack[-1]], source)
            elif key == "MOTION":
                if not nodes:
                    raise fail(lineno, "MOTION before any ROOT")
                if stack:
                    inner = nodes[_innermost_joint(stack)].name
                    raise fail(lineno, f"MOTION inside joint '{inner}' (missing '}}')")
                return nodes, idx
            else:
                raise fail(lineno, f"unexpected '{tok}' in HIERARCHY")
    if not seen_header:
        raise ClipError(f"{source}: empty file (expected 'HIERARCHY')")
    raise ClipError(f"{source}:{len(lines)}: file ends before 'MOTION'")


def _innermost_joint(stack: list[int]) -> int:
    return next(i for i in reversed(stack) if i >= 0)


def _read_channels(toks: list[str], k: int, lineno: int, node: RawNode, source: str) -> int:
    if node.channels is not None:
        raise ClipError(f"{source}:{lineno}: joint '{node.name}' has two CHANNELS lines")
    if k + 1 >= len(toks):
        raise ClipError(f"{source}:{lineno}: CHANNELS without a count")
    try:
        count = int(toks[k + 1])
    except ValueError:
        raise ClipError(
            f"{source}:{lineno}: CHANNELS count '{toks[k + 1]}' is not an integer"
        ) from None
    names = toks[k + 2 : k + 2 + count]
    if count < 0 or len(names) != count:
        raise ClipError(f"{source}:{lineno}: CHANNELS {count} lists {len(names)} channel names")
    out = []
    for name in names:
        norm = _CHANNELS.get(name.lower())
        if norm is None:
            raise ClipError(
                f"{source}:{lineno}: unknown channel '{name}' (expected X/Y/Z + position/rotation)"
            )
        if norm in out:
            raise ClipError(f"{source}:{lineno}: channel '{name}' listed twice")
        out.append(norm)
    node.channels = tuple(out)
    return k + 2 + count


def _floats(toks: list[str], n: int, lineno: int, what: str, source: str) -> FloatArray:
    if len(toks) < n:
        raise ClipError(f"{source}:{lineno}: {what} needs {n} numbers, got {len(toks)}")
    try:
        return np.array([float(t) for t in toks[:n]], dtype=np.float64)
    except ValueError:
        raise ClipError(f"{source}:{lineno}: {what} values {toks[:n]} are not numbers") from None


def parse_motion_header(lines: list[str], motion: int, source: str) -> tuple[int, float, int]:
    """Return frame count, frame time and the index of the first data line."""
    rest: list[tuple[int, str]] = []
    for i in range(motion + 1, len(lines)):
        if s := lines[i].strip():
            rest.append((i, s))
            if len(rest) == 2:
                break
    after = lines[motion].strip()[len("MOTION") :].strip()
    if after:
        raise ClipError(f"{source}:{motion + 1}: unexpected '{after}' after MOTION")
    if len(rest) < 1:
        raise ClipError(f"{source}:{motion + 1}: MOTION without 'Frames:'")
    i, s = rest[0]
    m = _FRAMES_RE.match(s)
    if m is None:
        raise ClipError(f"{source}:{i + 1}: expected 'Frames: N', found '{s}'")
    try:
        count = int(m.group(1))
    except ValueError:
        raise ClipError(f"{source}:{i + 1}: frame count '{m.group(1)}' is not an integer") from None
    if count < 0:
        raise ClipError(f"{source}:{i + 1}: negative frame count {count}")
    if len(rest) < 2:
        raise ClipError(f"{source}:{i + 1}: 'Frames:' without 'Frame Time:'")
    i, s = rest[1]
    m = _FRAME_TIME_RE.match(s)
    if m is None:
        raise ClipError(f"{source}:{i + 1}: expected 'Frame Time: seconds', found '{s}'")
    try:
        dt = float(m.group(1))
    except ValueError:
        raise ClipError(f"{source}:{i + 1}: frame time '{m.group(1)}' is not a number") from None
    if not np.isfinite(dt) or dt <= 0:
        raise ClipError(f"{source}:{i + 1}: frame time must be positive, got {m.group(1)}")
    return count, dt, i + 1


def parse_frames(lines: list[str], start: int, count: int, width: int, source: str) -> FloatArray:
    """Parse the frame lines in one vectorised step, locating problems only on failure."""
    block = lines[start:]
    tokens = " ".join(block).split()
    n_lines = sum(1 for s in block if s.strip())
    expected = count * width
    values: FloatArray | None = None
    if len(tokens) >= expected and (width == 0 or len(tokens) % width == 0):
        try:
            values = np.array(tokens, dtype=np.float64)
        except ValueError:
            values = None
    if values is not None and np.all(np.isfinite(values)):
        return values.reshape(-1, width) if width else np.zeros((max(count, n_lines), 0))
    # Slow path: find the first offending line for the message.
    frame = 0
    for i, raw in enumerate(block):
        toks = raw.split()
        if not toks:
            continue
        lineno = start + i + 1
        if len(toks) != width:
            raise ClipError(
                f"{source}:{lineno}: frame {frame + 1} has {len(toks)} values, "
                f"expected {width} (one per channel)"
            )
        for tok in toks:
            try:
                ok = np.isfinite(float(tok))
            except ValueError:
                ok = False
            if not ok:
                raise ClipError(f"{source}:{lineno}: frame {frame + 1}: '{tok}' is not a number")
        frame += 1
    last = start + len(block)
    raise ClipError(
        f"{source}:{last}: motion data truncated: 'Frames: {count}' but only {frame} frame lines"
    )
