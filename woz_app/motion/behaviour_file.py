"""The XML behaviour language (DESIGN §3.4): loading, instancing, inputs and saving.

Entry points: :func:`load_behaviour`, :func:`parse_behaviour` and :class:`Behaviour`.

A behaviour file mirrors the motion model: a CamelCase element is a motion or signal of that
class, its attributes are parameters and its CamelCase children its sub-motions, in order.  The
grammar, every tag and its attributes are described in ``docs/behaviour-language.md``; the
schema itself is :data:`woz_app.motion.xmlfile.tags.SPECS`.

Loading is all-or-nothing: the file is parsed with defusedxml (no DTDs, entities or external
references), validated against the schema, its clip files loaded and every definition built
once, and any problem raises :class:`~woz_app.motion.errors.BehaviourError` naming the file,
line, element and attribute.

Hostile files: the limits of :mod:`woz_app.limits` are checked before anything is built —
the file's size (``max_text_mb``), nesting depth (``max_xml_depth``, also once ``<Use>`` is
expanded), element count (``max_xml_elements``), the motion nodes every definition builds
with each ``<Use>`` and ``$name`` expanded (``max_motion_nodes``), times and durations
(``max_duration_s``) and the frames a motion graph or PCA analyses (``max_analysis_frames``);
a limit that is hit raises :class:`~woz_app.motion.errors.BehaviourLimitError`.  A ``src=``
must stay inside the behaviour file's folder (symlinks resolved) unless
``allow_outside_files`` is set.

Randomness and inputs
---------------------
Every instance a behaviour makes is seeded from the behaviour's seed (the ``seed=`` argument,
else the file's ``seed`` attribute, else one drawn from fresh entropy at load and recorded in
:attr:`Behaviour.seed`), the definition's name and how many instances of it were made before,
so the same seed and the same calls give the same samples: loading again with the recorded
seed replays a session.  Inputs belong to the behaviour: :meth:`Behaviour.feed` reaches every
instance (and every copy of one, :mod:`woz_app.motion.tree_copy`), and inside an instance an
input is read at the time the instance's root was last sampled at (the behaviour's own time),
wherever it sits in the tree.
"""

from __future__ import annotations

import os
import zlib
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from woz_app.errors import InputLimitError, OutsideFolderError, WozError
from woz_app.limits import Limits, current_limits
from woz_app.motion.base import Motion, adopt
from woz_app.motion.clip import ClipData
from woz_app.motion.errors import BehaviourError, BehaviourLimitError
from woz_app.motion.keyframes import ClipLoader, ClipLoaders
from woz_app.motion.plan import compile_tree
from woz_app.motion.pose import ChannelLayout, Pose
from woz_app.motion.signals import Input, Signal
from woz_app.motion.xmlfile.build import Builder, RootTime
from woz_app.motion.xmlfile.document import Document, reachable, validate
from woz_app.motion.xmlfile.expansion import check_expansion
from woz_app.motion.xmlfile.schema import Node, TagSpec
from woz_app.motion.xmlfile.tags import SPECS
from woz_app.motion.xmlfile.tree import parse_xml
from woz_app.motion.xmlfile.writer import to_xml
from woz_app.safe_files import confine, read_bytes

__all__ = ["Behaviour", "InputRoot", "fresh_seed", "load_behaviour", "parse_behaviour"]


class InputRoot(Motion):
    """The root of an instance that reads inputs: records the time it is sampled at.

    Transparent otherwise: same duration, layout, name and events as the wrapped motion.
    """

    def __init__(self, motion: Motion, clock: RootTime) -> None:
        self.motion = adopt(motion, motion.layout)
        self.clock = clock
        self.layout = motion.layout
        self.name = motion.name

    @property
    def children(self) -> Sequence[Motion]:
        """The wrapped motion."""
        return (self.motion,)

    @property
    def duration(self) -> float:
        """The wrapped motion's duration."""
        return self.motion.duration

    def set_layout(self, layout: ChannelLayout) -> None:
        """Move the wrapped tree onto ``layout``."""
        self.motion.set_layout(layout)
        self.layout = self.motion.layout

    def sample(self, t: float) -> Pose:
        """Record ``t`` as the behaviour time, then sample the wrapped motion."""
        self.clock.t = t
        return self.motion.sample(t)


class Behaviour:
    """A loaded behaviour file (see the module docstring).

    Build one with :func:`load_behaviour` or :func:`parse_behaviour`.
    """

    def __init__(
        self,
        doc: Document,
        *,
        seed: int | None,
        base_dir: Path | None,
        loaders: ClipLoaders,
        limits: Limits | None = None,
    ) -> None:
        self._doc = doc
        self._limits = limits if limits is not None else current_limits()
        if seed is None:
            seed = doc.seed if doc.seed is not None else fresh_seed()
        self.seed: int = seed
        """The seed every instance is drawn from: the one given, else the file's ``seed``,
        else one drawn from fresh entropy at load (log it to replay the session)."""
        self.base_dir = base_dir
        self._loaders = loaders
        self._clips: dict[int, ClipData] = {}
        self._cache: dict[int, Any] = {}
        self._counts: dict[str, int] = {}
        self._inputs: dict[str, Input] = {}
        self._built_inputs: set[str] = set()
        self._load_clips()
        self.layout: ChannelLayout = self._layout()
        for name in sorted(doc.inputs):
            node = doc.named.get(name)
            default: Any = 0.0
            if node is not None and node.tag == "Input":
                d = node.get("default")
                default = float(d[0]) if len(d) == 1 else np.asarray(d, dtype=np.float64)
            self._inputs[name] = Input(name, default)
        # build every definition once: construction errors surface now, with their line
        for name in doc.definitions:
            if name != "main":
                self._instance(name, count=False)
        self._main: Motion = self["main"]

    # ------------------------------------------------------------------ loading helpers
    def _load_clips(self) -> None:
        stack = list(reversed(self._doc.definitions.values()))
        while stack:  # depth first in file order, so the first bad clip is reported
            node = stack.pop()
            stack.extend(reversed(node.children))
            stack.extend(reversed(node.signals.values()))
            if node.tag == "Keyframes" and "src" in node.values:
                src = str(node.values["src"])
                self._confine(src, node)
                try:
                    self._clips[id(node)] = self._loaders.load(src, self.base_dir)
                except (WozError, OSError, ValueError) as exc:
                    raise self._doc.error(f"cannot load the clip: {exc}", node, "src") from None

    def _confine(self, src: str, node: Node) -> None:
        """Refuse a ``src=`` outside the behaviour's folder (unless ``allow_outside_files``).

        The folder is ``base_dir`` (the file's folder), else the current directory; symlinks
        are resolved, so a link inside the folder pointing out of it is refused too.
        """
        path, _ = ClipLoaders.split(src, self.base_dir)
        folder = self.base_dir if self.base_dir is not None else Path.cwd()
        try:
            confine(path, folder, limits=self._limits)
        except OutsideFolderError:
            raise self._doc.error(
                f"the clip file is outside the behaviour's folder {folder.resolve()}; "
                + Limits.how_to_raise("allow_outside_files"),
                node,
                "src",
            ) from None

    def _layout(self) -> ChannelLayout:
        joints = dict(self._doc.joints)
        morphs = dict(self._doc.morphs)
        for clip in self._clips.values():
            joints.update(dict.fromkeys(clip.rotations))
            morphs.update(dict.fromkeys(clip.weights))
        return ChannelLayout.standard().extended(joints, morphs)

    def _clip_source(self, node: Node) -> ClipData:
        return self._clips[id(node)]

    def _instance(self, name: str, *, count: bool = True) -> Motion | Signal:
        node = self._doc.named.get(name)
        if node is None:
            raise KeyError(name)
        k = self._counts.get(name, 0)
        if count:
            self._counts[name] = k + 1
        clock = RootTime()
        builder = Builder(
            self._doc,
            self.layout,
            self._inputs,
            self._clip_source,
            clock,
            self.base_dir,
            self._loaders,
            self._cache,
            np.random.default_rng(
                np.random.SeedSequence([self.seed, zlib.crc32(name.encode()), k, 1])
            ),
        )
        built = builder.build(node)
        self._built_inputs.update(builder.inputs_read)
        built.seed(np.random.SeedSequence([self.seed, zlib.crc32(name.encode()), k]))
        if isinstance(built, Motion):
            compile_tree(built)
            if builder.uses_inputs:
                return InputRoot(built, clock)
        return built  # type: ignore[no-any-return]

    # ------------------------------------------------------------------ public API
    @property
    def main(self) -> Motion:
        """The behaviour: the instance of ``main`` made at load time."""
        return self._main

    def __getitem__(self, name: str) -> Motion:
        """Return a fresh, independently seeded motion of the definition ``name``.

        Any named motion of the file may be instantiated (nested ones too).  Raises
        ``KeyError`` for an unknown name or a signal (use :meth:`signal` for those).
        """
        if name in self._doc.named and self._doc.named[name].spec.produces == "signal":
            raise KeyError(f"'{name}' is a signal: use behaviour.signal({name!r})")
        out = self._instance(name)
        assert isinstance(out, Motion)
        return out

    def signal(self, name: str) -> Signal:
        """Return a fresh instance of the named signal ``name`` (``KeyError`` otherwise)."""
        node = self._doc.named.get(name)
        if node is None or node.spec.produces != "signal":
            raise KeyError(f"no signal named '{name}'")
        out = self._instance(name)
        assert isinstance(out, Signal)
        return out

    def __contains__(self, name: object) -> bool:
        return name in self._doc.named

    def __iter__(self) -> Iterator[str]:
        return iter(self._doc.definitions)

    @property
    def definitions(self) -> tuple[str, ...]:
        """Top-level definition names, in file order."""
        return tuple(self._doc.definitions)

    @property
    def names(self) -> frozenset[str]:
        """Every name defined in the file (nested ones included)."""
        return frozenset(self._doc.named)

    @property
    def unused(self) -> frozenset[str]:
        """Top-level definitions ``main`` never uses (directly or through others)."""
        return frozenset(self._doc.definitions) - reachable(self._doc, "main")

    @property
    def inputs(self) -> frozenset[str]:
        """Names of the inputs the file reads.

        These are its ``$name`` bindings and ``<Input>`` elements, and the inputs elements
        read by default (``participant.speaking`` of the behaviour package's ``<Nod>``).
        """
        return self._doc.inputs | frozenset(self._built_inputs)

    def feed(self, name: str, t: float, value: float | npt.ArrayLike) -> None:
        """Feed input ``name`` the sample ``value`` taken at behaviour time ``t`` (seconds).

        Every instance made by this behaviour sees it (sample-and-hold).  A name the file does
        not read is accepted and ignored.
        """
        store = self._inputs.get(name)
        if store is None:
            store = Input(name)
            self._inputs[name] = store
        store.feed(t, value)

    @property
    def file(self) -> str | None:
        """The file it was loaded from (``None`` for text)."""
        return self._doc.file

    def to_xml(self, base_dir: str | Path | None = None) -> str:
        """Return the behaviour file text; ``src=`` paths are re-based on ``base_dir`` if given.

        The root carries this behaviour's seed, so loading the text gives the same samples.
        """
        rewrite = self._rebase(Path(base_dir)) if base_dir is not None else None
        return to_xml(self._doc, rewrite, seed=self.seed)

    def save(self, path: str | Path) -> None:
        """Write the behaviour to ``path`` (UTF-8); clip paths stay valid from its folder.

        A copy saved outside the folder of its clips names them with ``../`` paths, which
        load only with ``allow_outside_files`` (see :mod:`woz_app.limits`).
        """
        target = Path(path)
        target.write_text(self.to_xml(target.resolve().parent), encoding="utf-8")

    def _rebase(self, new_dir: Path) -> Any:
        old_dir = self.base_dir

        def rewrite(node: Node, key: str, text: str) -> str:
            if node.tag != "Keyframes" or key != "src":
                return text
            path, sep, fragment = text.partition("#")
            p = Path(path)
            if not p.is_absolute():
                p = (old_dir or Path.cwd()) / p
            try:
                rel = os.path.relpath(p.resolve(), new_dir.resolve())
            except ValueError:
                rel = str(p.resolve())
            return Path(rel).as_posix() + (sep + fragment if sep else "")

        return rewrite

    def __repr__(self) -> str:
        return (
            f"<Behaviour {self._doc.file or '<text>'}: {len(self._doc.definitions)} "
            f"definitions, inputs {sorted(self.inputs)}>"
        )


def fresh_seed() -> int:
    """Return a seed drawn from fresh entropy: a whole number in ``[0, 2**63)``."""
    return int(np.random.SeedSequence().generate_state(1, np.uint64)[0]) >> 1


def _specs(tags: Iterable[TagSpec]) -> Mapping[str, TagSpec]:
    extra = list(tags)
    if not extra:
        return SPECS
    out = dict(SPECS)
    for spec in extra:
        if spec.tag in SPECS:
            raise ValueError(f"tag <{spec.tag}> is part of the language and cannot be redefined")
        if spec.produces != "part" and spec.build is None:
            raise ValueError(f"tag <{spec.tag}> needs a build function")
        out[spec.tag] = spec
    return out


def _loaders(loaders: ClipLoaders | Mapping[str, ClipLoader] | None) -> ClipLoaders:
    if isinstance(loaders, ClipLoaders):
        return loaders
    return ClipLoaders(loaders)


def parse_behaviour(
    text: str | bytes,
    base_dir: str | Path | None = None,
    seed: int | None = None,
    *,
    file: str | None = None,
    loaders: ClipLoaders | Mapping[str, ClipLoader] | None = None,
    tags: Iterable[TagSpec] = (),
) -> Behaviour:
    """Load a behaviour from XML text.

    Parameters
    ----------
    text
        The document.
    base_dir
        Folder relative ``src=`` paths start from (default: the current directory).
    seed
        Overrides the file's ``seed`` attribute; with neither, a seed is drawn from fresh
        entropy and recorded in :attr:`Behaviour.seed`.
    file
        Name used in error messages.
    loaders
        Clip loaders by suffix (default: woz clip JSON only); the application registers
        BVH and glTF loaders here.
    tags
        Extra :class:`~woz_app.motion.xmlfile.schema.TagSpec` entries (new elements, e.g. the
        behaviour package's building blocks); a tag of the built-in language may not be
        redefined.

    Raises
    ------
    BehaviourError
        For any problem in the file (see the module docstring).
    """
    if seed is not None and (isinstance(seed, bool) or int(seed) != seed or seed < 0):
        raise BehaviourError(f"seed must be a whole number >= 0, got {seed!r}", file=file)
    specs = _specs(tags)
    limits = current_limits()
    try:
        doc = validate(parse_xml(text, file, limits=limits), specs, file, limits=limits)
        check_expansion(doc, limits)
        return Behaviour(
            doc,
            seed=seed,
            base_dir=None if base_dir is None else Path(base_dir),
            loaders=_loaders(loaders),
            limits=limits,
        )
    except RecursionError:  # only with limits raised far beyond what Python's stack holds
        raise BehaviourLimitError(
            "the behaviour nests too deeply for Python's stack; lower max_xml_depth "
            f"(now {limits.max_xml_depth}) and the nesting of the file",
            file=file,
        ) from None


def load_behaviour(
    path: str | Path,
    seed: int | None = None,
    *,
    loaders: ClipLoaders | Mapping[str, ClipLoader] | None = None,
    tags: Iterable[TagSpec] = (),
) -> Behaviour:
    """Load the behaviour file ``path`` (relative ``src=`` paths start at its folder).

    The file is read with :func:`woz_app.safe_files.read_bytes`: a regular file of at most
    ``max_text_mb``.

    Raises :class:`~woz_app.motion.errors.BehaviourError` for an unreadable or invalid file
    (:class:`~woz_app.motion.errors.BehaviourLimitError` for one past a limit).
    """
    p = Path(path)
    try:
        data = read_bytes(p, "max_text_mb", what="behaviour file")
    except InputLimitError as exc:
        raise BehaviourLimitError(_after_file(str(exc), p), file=str(p)) from None
    except OSError as exc:
        raise BehaviourError(_after_file(str(exc), p), file=str(p)) from None
    return parse_behaviour(data, p.parent, seed, file=str(p), loaders=loaders, tags=tags)


def _after_file(message: str, path: Path) -> str:
    """Return ``message`` without the ``path: `` it starts with (the error adds the file)."""
    return message.removeprefix(f"{path}: ")
