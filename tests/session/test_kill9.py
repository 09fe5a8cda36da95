"""A process killed with SIGKILL mid-stream leaves every completed line readable."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from woz_app.session import read_events

SCRIPT = textwrap.dedent(
    """
    import sys
    from datetime import datetime
    from pathlib import Path
    from woz_app.session import Session, SessionClock, SessionMetadata, marker

    s = Session.open(Path(sys.argv[1]), SessionMetadata(participant="K9"), SessionClock(),
                     when=datetime(2026, 1, 1))
    print(s.folder, flush=True)
    i = 0
    while True:
        s.log(marker(s.now(), f"line {i} " + "x" * (i % 300)))
        i += 1
    """
)


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs SIGKILL")
def test_sigkill_mid_stream_keeps_every_completed_line(tmp_path):
    proc = subprocess.Popen(
        [sys.executable, "-c", SCRIPT, str(tmp_path)],
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    try:
        assert proc.stdout is not None
        folder = proc.stdout.readline().strip()
        events = os.path.join(folder, "events.jsonl")
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            if os.path.exists(events) and os.path.getsize(events) > 200_000:
                break
            time.sleep(0.01)
        else:
            pytest.fail("the logging process wrote too little")
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
        if proc.stdout is not None:
            proc.stdout.close()
    assert proc.returncode == -signal.SIGKILL
    log = read_events(tmp_path / os.path.basename(folder) / "events.jsonl")
    assert log.events[0].type == "session_start"
    markers = log.of_type("marker")
    assert len(markers) > 100
    assert [m.fields["text"].split()[1] for m in markers] == [str(i) for i in range(len(markers))]
    times = [e.t for e in log.events]
    assert times == sorted(times)
