"""A process killed with SIGKILL mid-stream loses only the events of its last few milliseconds.

The child logs ``marker`` events as fast as it can and, after each :meth:`Session.log` returns,
records in a shared memory map how many events ``log`` accepted and when (session time read
right after ``log`` returned).  The parent kills it at a random moment, then compares: the
events accepted but missing from ``events.jsonl`` must all have been accepted within
``max_unwritten_s`` (plus slack for the scheduling of a loaded test machine) of the last one.
Three disks: a real file, a real file with ``fsync``, and a slow "disk" (a pipe the parent
drains at about 1 MB/s into the file; what is in the pipe when the child dies still reaches the
file, as the page cache would).  A writer without back-pressure falls behind by hundreds of
milliseconds with ``fsync`` or on the slow disk (measured: 0.5–0.8 s lost).
"""

from __future__ import annotations

import json
import os
import random
import signal
import struct
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

from woz_app.session import read_events

pytestmark = pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs SIGKILL")

RING = 1 << 20
"""Events whose ``t`` the child keeps in the map (a ring; far more than a run logs)."""

MAX_UNWRITTEN_S = 0.005
"""The writer's bound (``Session.open``'s default)."""

SLACK_S = 0.045
"""Room for the OS descheduling the child between reading the clock and ``log`` (2 shared
cores); a writer without back-pressure exceeds it by far on the slow disk."""

CHILD = textwrap.dedent(
    """
    import mmap, os, struct, sys
    from datetime import datetime
    from pathlib import Path
    from woz_app.session import Session, SessionClock, SessionMetadata, marker

    root, counter, fsync, pipe_fd = sys.argv[1], sys.argv[2], sys.argv[3] == "1", int(sys.argv[4])
    ring = int(sys.argv[5])
    with open(counter, "r+b") as fh:
        mem = mmap.mmap(fh.fileno(), 8 * (ring + 1))
    s = Session.open(Path(root), SessionMetadata(participant="K9"), SessionClock(),
                     when=datetime(2026, 1, 1), fsync=fsync)
    if pipe_fd >= 0:  # the slow disk: the log's descriptor now writes into the parent's pipe
        log = str(s.events_path)
        for name in os.listdir("/proc/self/fd"):
            try:
                if os.readlink(f"/proc/self/fd/{name}") == log:
                    os.dup2(pipe_fd, int(name))
            except OSError:
                pass
    print(s.folder, flush=True)
    put_t = struct.Struct("<d").pack_into
    put_n = struct.Struct("<q").pack_into
    i = 0
    while True:
        s.log(marker(s.now(), f"{i} " + "x" * (i % 300)))
        put_t(mem, 8 * (1 + i % ring), s.now())  # when log() returned: the event was accepted
        put_n(mem, 0, i + 1)
        i += 1
    """
)


def _drain(read_fd: int, log: Path, stop: threading.Event) -> None:
    """Copy the pipe into the log at about 1 MB/s until the child's end closes."""
    with log.open("ab") as out:
        while True:
            chunk = os.read(read_fd, 1024)
            if not chunk:
                return
            out.write(chunk)
            out.flush()
            if not stop.is_set():
                time.sleep(0.001)


def _run_and_kill(tmp_path: Path, *, fsync: bool, slow_disk: bool, run_s: float):
    """Return (folder, events accepted, the session time event ``i`` was accepted at)."""
    counter = tmp_path / "counter"
    counter.write_bytes(b"\0" * 8 * (RING + 1))
    read_fd, write_fd = os.pipe() if slow_disk else (-1, -1)
    proc = subprocess.Popen(
        [
            sys.executable,
            "-c",
            CHILD,
            str(tmp_path),
            str(counter),
            "1" if fsync else "0",
            str(write_fd),
            str(RING),
        ],
        stdout=subprocess.PIPE,
        text=True,
        pass_fds=(write_fd,) if slow_disk else (),
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    drain: threading.Thread | None = None
    stop = threading.Event()
    try:
        assert proc.stdout is not None
        folder = Path(proc.stdout.readline().strip())
        assert folder.is_dir(), "the child did not start its session"
        if slow_disk:
            os.close(write_fd)
            drain = threading.Thread(target=_drain, args=(read_fd, folder / "events.jsonl", stop))
            drain.start()
        time.sleep(run_s)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
        if proc.stdout is not None:
            proc.stdout.close()
        stop.set()
        if drain is not None:
            drain.join(30)
            os.close(read_fd)
    assert proc.returncode == -signal.SIGKILL
    raw = counter.read_bytes()
    (accepted,) = struct.unpack_from("<q", raw, 0)

    def t_of(i: int) -> float:
        return float(struct.unpack_from("<d", raw, 8 * (1 + i % RING))[0])

    return folder, accepted, t_of


@pytest.mark.slow
@pytest.mark.parametrize(
    ("fsync", "slow_disk"),
    [(False, False), (True, False), (False, True)],
    ids=["file", "file+fsync", "slow-disk"],
)
def test_sigkill_loses_only_the_last_milliseconds(tmp_path, fsync, slow_disk):
    seed = int.from_bytes(os.urandom(4), "little")
    rng = random.Random(seed)
    for trial in range(3):
        where = tmp_path / f"trial{trial}"
        where.mkdir()
        folder, accepted, t_of = _run_and_kill(
            where, fsync=fsync, slow_disk=slow_disk, run_s=rng.uniform(0.3, 0.9)
        )
        log = read_events(folder / "events.jsonl")
        assert log.events[0].type == "session_start"
        numbers = [int(str(m.fields["text"]).split()[0]) for m in log.of_type("marker")]
        assert numbers == list(range(len(numbers))), "completed lines are all there, in order"
        assert [e.t for e in log.events] == sorted(e.t for e in log.events)
        assert accepted > 100, "the child logged too little to test anything"
        lost = accepted - len(numbers)  # -1: killed between log() and its report
        span_s = t_of(accepted - 1) - t_of(len(numbers)) if lost > 0 else 0.0
        assert span_s <= MAX_UNWRITTEN_S + SLACK_S, (
            f"seed {seed} trial {trial}: {lost} accepted events (accepted over "
            f"{span_s * 1e3:.1f} ms) never reached the log"
        )


def test_a_complete_line_is_never_split_by_a_kill(tmp_path):
    folder, accepted, _ = _run_and_kill(tmp_path, fsync=False, slow_disk=False, run_s=0.3)
    lines = (folder / "events.jsonl").read_bytes().split(b"\n")
    for line in lines[:-1]:
        json.loads(line)  # every newline-terminated line is whole JSON
    assert accepted > 0
