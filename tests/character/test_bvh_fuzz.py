"""Robustness of the BVH reader: mutated real files and random bytes load, or raise a WozError
(ClipError, InputLimitError) with a one-line message naming the source — never another
exception, never a message quoting the file."""

from __future__ import annotations

import re

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.paths import TESTDATA
from woz_app.character.bvh import BvhFile, parse_bvh
from woz_app.character.bvh_clip import bvh_to_clip
from woz_app.errors import WozError
from woz_app.limits import Limits, use_limits

_FRAMES_KEPT = 6
_MARK = "QQSECRETQQ"  # a word the mutations insert: no message may repeat it (but as a name)


def _small(name: str) -> str:
    """The file's hierarchy and its first frames (a fast example that still parses)."""
    lines = (TESTDATA / "bvh" / name).read_text().splitlines()
    motion = next(i for i, line in enumerate(lines) if line.strip().upper() == "MOTION")
    head = [*lines[: motion + 1], f"Frames: {_FRAMES_KEPT}", lines[motion + 2]]
    return "\n".join(head + lines[motion + 3 : motion + 3 + _FRAMES_KEPT]) + "\n"


SAMPLES = [
    _small(name)
    for name in (
        "bvh_test2.bvh",
        "cmu_12_01_walk.bvh",
        "full_precision_frame_time.bvh",
        "test_freebvh.bvh",
    )
]
_TOKENS = [
    "{",
    "}",
    "ROOT",
    "JOINT",
    "End Site",
    "OFFSET",
    "CHANNELS",
    "MOTION",
    "Frames:",
    "Frame Time:",
    "6",
    "0",
    "-1",
    "nan",
    "inf",
    "1e309",
    "1e300",
    "300000000",
    "99999999999999999999",
    "Xrotation",
    "\n",
    "\t",
    "\x00",
    "\ufeff",
    _MARK,
]
_MUTATION = st.tuples(
    st.sampled_from(["insert", "replace", "delete", "duplicate_line", "drop_line"]),
    st.floats(0.0, 1.0, exclude_max=True),
    st.one_of(st.sampled_from(_TOKENS), st.text(max_size=6)),
)
# small limits keep every example fast; the limits themselves are tested in test_bvh_limits
_LIMITS = Limits.from_text("bvh_max_frames=5000,bvh_max_joints=300,max_array_mb=64")


def _mutate(text: str, mutations: list[tuple[str, float, str]]) -> str:
    for kind, where, payload in mutations:
        if kind in ("duplicate_line", "drop_line"):
            lines = text.splitlines(keepends=True)
            if not lines:
                continue
            k = int(where * len(lines))
            lines[k:k] = [lines[k]] if kind == "duplicate_line" else []
            if kind == "drop_line":
                del lines[k]
            text = "".join(lines)
            continue
        k = int(where * (len(text) + 1))
        if kind == "insert":
            text = text[:k] + payload + text[k:]
        elif kind == "replace":
            text = text[:k] + payload + text[k + len(payload) :]
        else:
            text = text[:k] + text[k + 1 + len(payload) :]
    return text


def _outcome(text: str) -> None:
    """Parse and convert ``text``; any error must be a one-line WozError naming the source."""
    with use_limits(_LIMITS):
        try:
            bvh = parse_bvh(text, source="fuzz.bvh")
            assert isinstance(bvh, BvhFile)
            if bvh.n_frames:
                bvh_to_clip(bvh)
        except WozError as exc:
            message = str(exc)
            assert re.match(r"^fuzz\.bvh(:\d+(:\d+)?)?: ", message), message
            assert "\n" not in message, message
            # only a joint name may be shown, quoted and short: never other text of the file
            assert _MARK not in re.sub(r"'[^']{0,40}'", "", message), message


@settings(
    max_examples=200,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(
    sample=st.sampled_from(SAMPLES),
    mutations=st.lists(_MUTATION, min_size=1, max_size=4),
)
def test_mutated_real_files(sample: str, mutations: list[tuple[str, float, str]]) -> None:
    _outcome(_mutate(sample, mutations))


@settings(max_examples=100, deadline=None, derandomize=True)
@given(data=st.binary(max_size=300))
def test_random_bytes(data: bytes) -> None:
    _outcome(data.decode("latin-1"))


@settings(max_examples=100, deadline=None, derandomize=True)
@given(
    tail=st.lists(st.sampled_from(_TOKENS), max_size=30).map(" ".join),
)
def test_random_tokens_after_a_header(tail: str) -> None:
    _outcome("HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\n" + tail)
