"""The functional model of animation.

Every animation is a function of time to a character's :class:`Pose`; transforms and
combinators of motions are motions too.  See ``docs/motion.md`` for a tour and
``docs/behaviour-language.md`` for the XML behaviour language.

Class catalogue (Python name = XML tag; constructor keywords are listed in each module's
docstring under "Constructor keywords")
---------------------------------------------------------------------------------------
* primitives: :class:`Keyframes` (:mod:`.keyframes`), :class:`Zero`, :class:`Procedural`
  (:mod:`.primitives`)
* built-in procedural behaviours: :class:`LookAt` (gaze at a target point, live;
  :mod:`.lookat`)
* signals: :class:`Curve`, :class:`Const`, :class:`Input` (:mod:`.signals`)
* transforms: :class:`TimeScale`, :class:`TimeWarp`, :class:`TimeOffset`, :class:`SubMotion`,
  :class:`Scale`, :class:`Mask`, :class:`Reposition` (:mod:`.transforms`), :class:`Loop`
  (:mod:`.loop`)
* combiners: :class:`Add`, :class:`Subtract`, :class:`Blend`, :class:`MultiBlend`,
  :class:`Override` (:mod:`.combiners`), :class:`Sequence` (:mod:`.sequence`)
* choices: :class:`Choice`, :class:`RandomChoice`, :class:`FSM` with :class:`State` and
  :class:`Transition` (:mod:`.choice`)
* analysis: :class:`MotionGraph` (:mod:`.motion_graph`), :class:`PCA` / :class:`PCAModel`
  (:mod:`.pca`)
* the XML behaviour language: :func:`load_behaviour`, :func:`parse_behaviour`,
  :class:`Behaviour` (:mod:`.behaviour_file`; schema and loader in :mod:`.xmlfile`)
* random parameters: :func:`uniform`, :func:`normal` (:mod:`.params`); seeding and the
  restart protocol: :mod:`.node`; cross-fades: :mod:`.transition`; pose arithmetic:
  :mod:`.ops`; quaternions: :mod:`.quat`.

Random access vs live
---------------------
``motion.random_access`` tells.  Random access (any time, any order): ``Keyframes``, ``Zero``
(literal duration), ``Procedural`` (unless ``stateful=True`` or fed by an ``Input``),
``Curve``, ``Const``, the time/space/channel transforms, the combiners, ``Sequence`` and
``Loop`` whenever all their children are, and none of their parameters is a ``uniform``/
``normal`` distribution.  Live (time only moves forward; earlier times are clamped, never an
error): ``Choice``, ``RandomChoice``, ``FSM``, ``LookAt`` (an earlier time resets it and
snaps to the target), ``Loop`` over a live child or with ``accumulate_root``, ``Input``, and
anything containing one of these or a random parameter.
Every random draw comes from the tree's seeded generators (:meth:`Node.seed`), so equal
seeds, inputs, events and sample times give identical poses (a node never seeded draws from
fresh entropy).

Composition never changes a child: a subtree given to two parents (or twice to one) is
stored once as is and otherwise as a private copy (:func:`adopt`, :mod:`.tree_copy`).
"""

from __future__ import annotations

from woz_app.motion.base import Motion, adopt, adopt_all, wrap
from woz_app.motion.behaviour_file import Behaviour, load_behaviour, parse_behaviour
from woz_app.motion.choice import FSM, Choice, RandomChoice, State, Transition
from woz_app.motion.clip import ClipData, Interpolation, Track, load_clip_json, save_clip_json
from woz_app.motion.combiners import Add, Blend, MultiBlend, Override, Subtract
from woz_app.motion.errors import BehaviourError, BehaviourLimitError, ClipError, MotionError
from woz_app.motion.keyframes import ClipLoader, ClipLoaders, Keyframes
from woz_app.motion.lookat import GazeAngles, LookAt
from woz_app.motion.loop import Loop
from woz_app.motion.motion_graph import MotionGraph
from woz_app.motion.node import Node
from woz_app.motion.params import Normal, Number, Random, Uniform, normal, parse_number, uniform
from woz_app.motion.pca import PCA, PCAModel
from woz_app.motion.plan import compile_tree, sample_all
from woz_app.motion.pose import ChannelLayout, Pose
from woz_app.motion.primitives import Procedural, Zero
from woz_app.motion.sequence import Sequence
from woz_app.motion.signals import Const, Curve, Input, Signal, SignalLike, as_signal
from woz_app.motion.transforms import (
    Mask,
    Reposition,
    Scale,
    SubMotion,
    TimeOffset,
    TimeScale,
    TimeWarp,
)

__all__ = [
    "FSM",
    "PCA",
    "Add",
    "Behaviour",
    "BehaviourError",
    "BehaviourLimitError",
    "Blend",
    "ChannelLayout",
    "Choice",
    "ClipData",
    "ClipError",
    "ClipLoader",
    "ClipLoaders",
    "Const",
    "Curve",
    "GazeAngles",
    "Input",
    "Interpolation",
    "Keyframes",
    "LookAt",
    "Loop",
    "Mask",
    "Motion",
    "MotionError",
    "MotionGraph",
    "MultiBlend",
    "Node",
    "Normal",
    "Number",
    "Override",
    "PCAModel",
    "Pose",
    "Procedural",
    "Random",
    "RandomChoice",
    "Reposition",
    "Scale",
    "Sequence",
    "Signal",
    "SignalLike",
    "State",
    "SubMotion",
    "Subtract",
    "TimeOffset",
    "TimeScale",
    "TimeWarp",
    "Track",
    "Transition",
    "Uniform",
    "Zero",
    "adopt",
    "adopt_all",
    "as_signal",
    "compile_tree",
    "load_behaviour",
    "load_clip_json",
    "normal",
    "parse_behaviour",
    "parse_number",
    "sample_all",
    "save_clip_json",
    "uniform",
    "wrap",
]
