#!/usr/bin/env python3
"""Make the audio and viseme tracks of the demo utterance library (utterances/demo).

Every utterance's text in utterances/demo/utterances.toml is spoken by festival with the US
English "slt" HTS voice (Debian: apt-get install festival festvox-us-slt-hts), trimmed to
20 ms of silence before the first phone, resampled to 22.05 kHz and written as 16-bit mono
WAV to audio/<id>.wav; its viseme track (visemes/<id>.json) comes from festival's own phone
timings through the lip-sync pipeline's phone → viseme stage (coarticulation).  This is
`woz-app utterances build utterances/demo --tts festival --force`, run with the demo's
settings; afterwards the library is checked as `woz-app check utterances/demo` does.

    .venv/bin/python scripts/make_demo_library.py [--library utterances/demo]

Festival's output depends on its version and voice data only (it uses no random numbers), so
a rerun on the same Debian release reproduces the files.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from woz_app.commands.check_library import check_library  # noqa: E402
from woz_app.commands.utterances import ProgressBar, build_library  # noqa: E402
from woz_app.errors import WozError  # noqa: E402

RATE_HZ = 22050


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--library", type=Path, default=ROOT / "utterances" / "demo")
    args = parser.parse_args()
    progress = ProgressBar(0)
    try:
        report = build_library(
            args.library, tts="festival", force=True, rate_hz=RATE_HZ, progress=progress
        )
    except WozError as exc:
        progress.finish()
        print(f"make_demo_library: {exc}", file=sys.stderr)
        return 1
    progress.finish()
    for line in report.made:
        print(f"made {line}")
    for line in report.notes + report.failed:
        print(f"make_demo_library: {line}", file=sys.stderr)
    status, out, err = check_library(args.library)
    for line in out:
        print(line)
    for line in err:
        print(line, file=sys.stderr)
    files = [
        p for sub in ("audio", "visemes") for p in (args.library / sub).glob("*") if p.is_file()
    ]
    total = sum(p.stat().st_size for p in files)
    print(f"{args.library}: {len(files)} files, {total / 2**20:.2f} MiB")
    return 1 if report.failed or status else 0


if __name__ == "__main__":
    raise SystemExit(main())
