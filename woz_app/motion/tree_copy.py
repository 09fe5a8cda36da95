"""Private copies of motion trees: :func:`copy_tree` and :func:`adopt` (DESIGN §3.2).

Building a tree never changes another tree: a combinator stores a child as it is only when no
other parent owns it and it already lies on the combinator's layout; otherwise it stores a
private copy (:func:`adopt`) and moves only that copy onto its layout.  A subtree used in two
places therefore behaves as two independent copies.

What a copy shares and what it copies
-------------------------------------
A copy *shares* what never changes and what is live input or output of the program:

* channel layouts, clip data and tracks, poses, distributions (``uniform``/``normal``),
  frozen dataclasses (PCA models, viseme maps, ...), enums, numpy arrays marked read-only,
  functions, classes and modules;
* :class:`~woz_app.motion.signals.Input` signals (the live inputs: feeding one reaches every
  copy that reads it);
* the attributes a node class names in :attr:`~woz_app.motion.node.Node.shared_attributes`
  (the decision log an automatic behaviour records into, character stages' skeleton data).

Everything else is *copied*: every node (with its live state: a choice's active child, a
fade, a loop's cycle), writeable arrays, containers, and plain objects holding state.  A
node's random generator is not copied but spawned from the original's
(``Generator.spawn``): deterministic, and independent of the original's stream (seeding the
root with :meth:`~woz_app.motion.node.Node.bind_rng` re-spawns every generator anyway).  A
compiled plan is never copied: a copy starts with ``_plan = None``.  Aliases are preserved
(an object reached twice is copied once).
"""

from __future__ import annotations

import copy
import dataclasses
import enum
import types
from collections import deque
from typing import Any, Final, TypeVar

import numpy as np

from woz_app.motion.clip import ClipData, Track
from woz_app.motion.node import Node
from woz_app.motion.params import Random
from woz_app.motion.pose import ChannelLayout, Pose
from woz_app.motion.signals import Input

__all__ = ["copy_tree"]

N = TypeVar("N", bound=Node)

_ATOMIC: Final[frozenset[type]] = frozenset(
    {type(None), bool, int, float, complex, str, bytes, range, slice, type(Ellipsis)}
)
_SHARED: Final[tuple[type, ...]] = (
    ChannelLayout,
    ClipData,
    Track,
    Pose,
    Random,
    enum.Enum,
    type,
    types.FunctionType,
    types.BuiltinFunctionType,
    types.ModuleType,
    np.generic,
    np.dtype,
)


def copy_tree(root: N) -> N:
    """Return a private deep copy of the tree under ``root`` (see the module docstring).

    The copy samples exactly as ``root`` does from here on (same parameters, same live state)
    until either is restarted; nothing done to one reaches the other, except through the
    shared live inputs and outputs.  The copy's root is unowned (a parent may store it as is).
    """
    memo: dict[int, Any] = {}
    out: N = _copy(root, memo)
    out._owned = False
    return out


def _copy(obj: Any, memo: dict[int, Any]) -> Any:
    cls = type(obj)
    if cls in _ATOMIC:
        return obj
    key = id(obj)
    hit = memo.get(key, memo)
    if hit is not memo:
        return hit
    if isinstance(obj, Node):
        return obj if isinstance(obj, Input) else _copy_node(obj, memo)
    if cls is list:
        new_list: list[Any] = []
        memo[key] = new_list
        new_list.extend([x if type(x) in _ATOMIC else _copy(x, memo) for x in obj])
        return new_list
    if cls is tuple:
        items = tuple([x if type(x) in _ATOMIC else _copy(x, memo) for x in obj])
        memo[key] = items
        return items
    if cls is dict:
        new_dict: dict[Any, Any] = {}
        memo[key] = new_dict
        for k, v in obj.items():
            new_dict[k] = v if type(v) in _ATOMIC else _copy(v, memo)
        return new_dict
    if isinstance(obj, np.ndarray):
        arr = obj if not obj.flags.writeable else obj.copy()
        memo[key] = arr
        return arr
    if isinstance(obj, _SHARED) or _frozen_dataclass(obj):
        return obj
    if isinstance(obj, (dict, list, deque)):  # subclasses: OrderedDict, defaultdict, ...
        container: Any = copy.copy(obj)  # keeps the kind (a default factory, a maximum length)
        memo[key] = container
        container.clear()
        if isinstance(obj, dict):
            container.update({k: _copy(v, memo) for k, v in obj.items()})
        else:
            container.extend(_copy(x, memo) for x in obj)
        return container
    if cls in (set, frozenset):
        out = cls(_copy(x, memo) for x in obj)
        memo[key] = out
        return out
    if isinstance(obj, types.MethodType):
        owner = obj.__self__
        bound = (
            types.MethodType(obj.__func__, _copy(owner, memo)) if isinstance(owner, Node) else obj
        )
        memo[key] = bound
        return bound
    if isinstance(obj, np.random.Generator):
        gen = np.random.Generator(type(obj.bit_generator)())
        gen.bit_generator.state = obj.bit_generator.state
        memo[key] = gen
        return gen
    if hasattr(obj, "__dict__") or _slots(cls):
        return _copy_object(obj, memo)
    return obj  # an object of an unknown C type: shared


def _frozen_dataclass(obj: Any) -> bool:
    params = getattr(type(obj), "__dataclass_params__", None)
    return params is not None and bool(params.frozen) and dataclasses.is_dataclass(obj)


def _slots(cls: type) -> tuple[str, ...]:
    if not hasattr(cls, "__slots__"):
        return ()
    names: list[str] = []
    for klass in cls.__mro__:
        s = klass.__dict__.get("__slots__", ())
        names.extend((s,) if isinstance(s, str) else s)
    return tuple(n for n in names if n not in ("__dict__", "__weakref__"))


def _copy_object(obj: Any, memo: dict[int, Any]) -> Any:
    cls: Any = type(obj)
    new = cls.__new__(cls)
    memo[id(obj)] = new
    for name in _slots(cls):
        try:
            value = object.__getattribute__(obj, name)
        except AttributeError:
            continue
        object.__setattr__(new, name, _copy(value, memo))
    state = getattr(obj, "__dict__", None)
    if state is not None:
        new.__dict__.update({k: _copy(v, memo) for k, v in state.items()})
    return new


def _copy_node(obj: Node, memo: dict[int, Any]) -> Node:
    cls = type(obj)
    new = cls.__new__(cls)
    memo[id(obj)] = new
    shared = cls.shared_attributes
    state = new.__dict__
    for k, v in obj.__dict__.items():
        if k == "_rng":
            state[k] = None if v is None else v.spawn(1)[0]
        elif k == "_plan":
            continue
        elif type(v) in _ATOMIC or k in shared:
            state[k] = v
        else:
            state[k] = _copy(v, memo)
    if hasattr(cls, "_plan"):
        state["_plan"] = None
    return new
