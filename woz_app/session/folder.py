"""Session folders: ``sessions/<YYYYmmdd-HHMMSS>_<participant>/``, never overwritten (DESIGN §7).

The name is built from a time *given* by the caller (this module reads no clock) and a
participant ID made safe for file names.  When the folder exists already, the next free name
with a ``-2``, ``-3`` … suffix is taken (``collision="suffix"``), or
:class:`~woz_app.session.errors.SessionFileError` is raised (``collision="error"``); an
existing folder is never written into.
"""

from __future__ import annotations

import re
import unicodedata
from datetime import datetime
from pathlib import Path
from typing import Final, Literal

from woz_app.session.errors import SessionFileError

__all__ = ["create_session_folder", "sanitise_participant", "session_folder_name"]

_UNSAFE: Final = re.compile(r"[^A-Za-z0-9._-]+")
_MAX_ID_CHARS: Final = 64
_MAX_SUFFIX: Final = 999


def sanitise_participant(participant: str) -> str:
    """Return ``participant`` made safe as part of a file name on every common file system.

    Accents are stripped, whitespace and other unsafe characters become ``_``, leading dots and
    separators are removed and the result is cut to 64 characters.

    Raises
    ------
    SessionFileError
        If nothing usable remains (an empty or all-symbol ID).

    Examples
    --------
    >>> sanitise_participant(" P 07/ä ")
    'P_07_a'
    """
    text = unicodedata.normalize("NFKD", participant).encode("ascii", "ignore").decode()
    text = _UNSAFE.sub("_", text.strip()).strip("._-")
    text = text[:_MAX_ID_CHARS].rstrip("._-")
    if not text:
        raise SessionFileError(f"participant ID {participant!r} has no usable characters")
    return text


def session_folder_name(when: datetime, participant: str) -> str:
    """Return ``<YYYYmmdd-HHMMSS>_<participant>`` for a session started at ``when``."""
    return f"{when:%Y%m%d-%H%M%S}_{sanitise_participant(participant)}"


def create_session_folder(
    root: Path,
    participant: str,
    when: datetime,
    collision: Literal["suffix", "error"] = "suffix",
) -> Path:
    """Create and return a new, empty session folder under ``root`` (created if missing).

    Parameters
    ----------
    root
        The sessions directory.
    participant
        Participant ID (sanitised for the name).
    when
        Session start time used in the name (local time is usual).
    collision
        What to do when the name exists: take ``<name>-2``, ``<name>-3`` … or raise.

    Raises
    ------
    SessionFileError
        If ``root`` cannot be created or written, or the name exists and ``collision`` is
        ``"error"``.
    """
    base = session_folder_name(when, participant)
    try:
        root.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SessionFileError(
            f"cannot create the sessions folder {root}: {exc.strerror or exc}", root
        ) from exc
    for n in range(1, _MAX_SUFFIX + 1):
        folder = root / (base if n == 1 else f"{base}-{n}")
        try:
            folder.mkdir(exist_ok=False)
        except FileExistsError as exc:
            if collision == "error":
                raise SessionFileError(f"session folder {folder} exists already", folder) from exc
            continue
        except OSError as exc:
            raise SessionFileError(
                f"cannot create the session folder {folder}: {exc.strerror or exc}", folder
            ) from exc
        return folder
    raise SessionFileError(f"too many sessions named {base} in {root}", root)
