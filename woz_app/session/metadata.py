"""``session.json``: who, what and with which files a session ran (DESIGN §7).

:class:`SessionMetadata` holds what the desk knows when a session starts; files named in it
(character, utterance library, behaviour) are recorded with the SHA-256 of their content so an
analysis can tell exactly which version ran.  Its ``files`` list names every single file the
session read (model, character file, clips, behaviour and its clips, utterance audio and
tracks, scenario), wherever it lives, each ``{"path", "sha256", "role"}``
(:func:`read_files` hashes them when the session starts).  :func:`write_session_json` writes
atomically (temporary file, then rename), so the file is always complete.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

from woz_app.errors import InputFileError, InputLimitError
from woz_app.safe_files import parse_json, read_bytes
from woz_app.session.clock import ClockEpoch
from woz_app.session.errors import SessionFileError
from woz_app.session.events import JsonValue

__all__ = [
    "SESSION_FORMAT_VERSION",
    "FileRef",
    "ReadFile",
    "SessionMetadata",
    "file_sha256",
    "read_files",
    "read_session_json",
    "write_session_json",
]

SESSION_FORMAT_VERSION: Final = 1
"""Version of the session folder format written into ``session.json``."""


def file_sha256(path: Path) -> str:
    """Return the hex SHA-256 of a file, or of a folder's files (sorted relative paths + bytes).

    Raises
    ------
    SessionFileError
        If the path cannot be read.
    """
    digest = hashlib.sha256()
    try:
        if path.is_dir():
            for sub in sorted(p for p in path.rglob("*") if p.is_file()):
                digest.update(sub.relative_to(path).as_posix().encode() + b"\0")
                digest.update(sub.read_bytes())
        else:
            with path.open("rb") as fh:
                for chunk in iter(lambda: fh.read(1 << 20), b""):
                    digest.update(chunk)
    except OSError as exc:
        raise SessionFileError(f"cannot read {path} to hash it: {exc}", path) from exc
    return digest.hexdigest()


@dataclass(frozen=True, slots=True)
class FileRef:
    """A file (or folder) a session used, with its content hash.

    Attributes
    ----------
    path
        The path as given (absolute paths are recommended).
    sha256
        Hex SHA-256 of the content (see :func:`file_sha256`).
    """

    path: str
    sha256: str

    @classmethod
    def of(cls, path: Path) -> FileRef:
        """Hash ``path`` now and return the reference."""
        return cls(path=str(path), sha256=file_sha256(path))

    def to_json(self) -> dict[str, JsonValue]:
        """Return ``{"path": …, "sha256": …}``."""
        return {"path": self.path, "sha256": self.sha256}


@dataclass(frozen=True, slots=True)
class ReadFile:
    """One file a session read: path, content hash and what it was for.

    Attributes
    ----------
    path
        Absolute path.
    sha256
        Hex SHA-256 of the content.
    role
        What it was (``model``, ``clip``, ``behaviour``, ``utterance_audio`` …; see
        :mod:`woz_app.control.session_files`).
    """

    path: str
    sha256: str
    role: str

    @classmethod
    def of(cls, path: Path, role: str) -> ReadFile:
        """Hash ``path`` now and return the entry.

        Raises
        ------
        SessionFileError
            If the file cannot be read.
        """
        return cls(path=str(path), sha256=file_sha256(path), role=role)

    def to_json(self) -> dict[str, JsonValue]:
        """Return ``{"path": …, "sha256": …, "role": …}``."""
        return {"path": self.path, "sha256": self.sha256, "role": self.role}


def read_files(entries: Iterable[tuple[str, Path]]) -> tuple[ReadFile, ...]:
    """Hash ``(role, path)`` entries now; a file listed twice is kept once (its first role).

    Paths are made absolute; a path that is not a regular file (gone since it was read, a
    folder) is left out.

    Raises
    ------
    SessionFileError
        If a file exists but cannot be read.
    """
    out: list[ReadFile] = []
    seen: set[Path] = set()
    for role, path in entries:
        full = Path(path).absolute()
        key = full.resolve()
        if key in seen or not full.is_file():
            continue
        seen.add(key)
        out.append(ReadFile.of(full, role))
    return tuple(out)


@dataclass(frozen=True, slots=True)
class SessionMetadata:
    """The contents of ``session.json``.

    Attributes
    ----------
    participant
        Participant ID as typed (the folder name uses the sanitised form).
    condition, operator, notes
        Free text from the session panel; may be empty.
    app_version
        ``woz_app.__version__``.
    git_revision
        The commit the program ran from, when known.
    character, utterances, behaviour
        Files used, with content hashes; ``None`` when not used.
    seed
        Seed of the behaviours' random generators, when set.
    files
        Every file the session read (written as ``files``: a list of ``{"path", "sha256",
        "role"}``).
    extra
        Further JSON fields (devices, parameters …).
    """

    participant: str
    condition: str = ""
    operator: str = ""
    notes: str = ""
    app_version: str = ""
    git_revision: str | None = None
    character: FileRef | None = None
    utterances: FileRef | None = None
    behaviour: FileRef | None = None
    seed: int | None = None
    extra: Mapping[str, JsonValue] = field(default_factory=dict)
    files: tuple[ReadFile, ...] = ()

    def to_json(
        self,
        epoch: ClockEpoch | None,
        folder_name: str = "",
        end: Mapping[str, JsonValue] | None = None,
    ) -> dict[str, JsonValue]:
        """Return the ``session.json`` object.

        Parameters
        ----------
        epoch
            The session clock's epoch (``clock_epoch``: wall-clock seconds at ``t = 0``).
        folder_name
            The session folder's name (recorded for convenience).
        end
            Fields known only at the end (``duration_s``, ``end_reason``) or ``None``.
        """

        def ref(r: FileRef | None) -> JsonValue:
            return None if r is None else r.to_json()

        out: dict[str, JsonValue] = {
            "format_version": SESSION_FORMAT_VERSION,
            "session": folder_name,
            "participant": self.participant,
            "condition": self.condition,
            "operator": self.operator,
            "notes": self.notes,
            "app_version": self.app_version,
            "git_revision": self.git_revision,
            "character": ref(self.character),
            "utterances": ref(self.utterances),
            "behaviour": ref(self.behaviour),
            "seed": self.seed,
            "files": [f.to_json() for f in self.files],
            "clock_epoch": None if epoch is None else epoch.wall_time_s,
            "clock": "monotonic seconds since session start (time.perf_counter_ns)",
        }
        out.update(self.extra)
        if end is not None:
            out.update(end)
        return out


def write_session_json(folder: Path, data: Mapping[str, JsonValue]) -> Path:
    """Write ``folder/session.json`` atomically and return its path.

    Raises
    ------
    SessionFileError
        If the file cannot be written (or ``data`` is not JSON-serialisable).
    """
    target = folder / "session.json"
    tmp = folder / ".session.json.tmp"
    try:
        text = json.dumps(data, indent=2, ensure_ascii=False, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise SessionFileError(f"session metadata is not valid JSON: {exc}", target) from exc
    try:
        with tmp.open("w", encoding="utf-8") as fh:
            fh.write(text + "\n")
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except OSError as exc:
        raise SessionFileError(f"cannot write {target}: {exc.strerror or exc}", target) from exc
    return target


def read_session_json(folder: Path | str) -> dict[str, Any]:
    """Return the parsed ``folder/session.json`` (at most ``max_text_mb``).

    Raises
    ------
    SessionFileError
        If it is missing, unreadable, not a regular file, too large, not UTF-8, not JSON
        (``NaN`` and nesting deeper than ``max_json_depth`` included) or not a JSON object.
        The message names the file and never quotes its content.
    """
    path = Path(folder) / "session.json"
    try:
        data = parse_json(
            read_bytes(path, "max_text_mb", what="session file"), path, what="session file"
        )
    except (InputFileError, InputLimitError) as exc:
        raise SessionFileError(str(exc), path) from exc
    except ValueError as exc:
        raise SessionFileError(f"{path}: not valid JSON ({exc})", path) from exc
    if not isinstance(data, dict):
        raise SessionFileError(f"{path}: does not hold a JSON object", path)
    return data
