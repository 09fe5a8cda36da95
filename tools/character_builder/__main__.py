"""``python -m tools.character_builder [OUT_DIR]`` (default ``characters/ada``)."""

from __future__ import annotations

import sys

from tools.character_builder import build_character


def main(argv: list[str]) -> int:
    """Build the character into ``argv[0]`` or ``characters/ada``."""
    out = argv[0] if argv else "characters/ada"
    path = build_character(out)
    sys.stdout.write(f"wrote {path}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
