"""Framings that follow the character: :class:`FramingTracker` (no GL, no clock).

The default framings (:func:`~woz_app.render.framing.framing_camera`) are computed once from
the character's rest pose.  A clip with root motion (a walk) carries the character out of
such a frame, and a raised hand leaves the conversational frame at the top.  The tracker
moves the framing's camera with the character, frame by frame, from a few body points of
each frame's pose (:class:`BodyPoints`: the hips, the head and the hands, world metres):

* the *goal* is the rest framing shifted by the hips' horizontal displacement and the head's
  vertical one; the top of the frame rises to keep :data:`HAND_HEADROOM` of the height above
  a raised hand (the camera backs off to keep the span in the field of view);
* a *dead zone* of :data:`DEAD_ZONE_FRACTION` of the height: the goal moves only by what the
  body points move beyond it, so sway of a few centimetres never moves the camera;
* the camera follows the goal as a critically damped spring with ``time_constant_s`` (the
  time to cover 63 % of a step), with the goal's own velocity fed forward so that a steady
  walk is followed without lag; a jump of the goal of more than :data:`CUT_FRACTION` of the
  height in one frame (a clip restarting) is followed without that feed-forward.

Everything is driven by the frame times handed to :meth:`FramingTracker.update` (seconds):
the same times and points give the same cameras, and a time earlier than the last one
restarts the tracker at its goal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from woz_app.motion.arrays import FloatArray
from woz_app.render.framing import (
    MARGIN_FRACTION,
    YFOV_DEG,
    FigureHeights,
    Framing,
    box_in_view,
    character_box,
    effective_framing,
    framed_span,
    span_camera,
)
from woz_app.render.orbit import OrbitCamera

__all__ = [
    "CUT_FRACTION",
    "DEAD_ZONE_FRACTION",
    "HAND_HEADROOM",
    "MAX_FOLLOW_SPEED",
    "BodyPoints",
    "FramingTracker",
    "body_points",
    "drawable_points",
    "drawable_rest_points",
    "posed_camera",
    "rest_points",
    "view_warning",
]

Vec3 = tuple[float, float, float]

DEAD_ZONE_FRACTION = 0.03
"""Body movement below this fraction of the height (5 cm for a 1.7 m adult) is ignored."""
HAND_HEADROOM = 0.2
"""Room kept above a hand joint (fingers and a margin), as a fraction of the height."""
MAX_FOLLOW_SPEED = 2.0
"""The goal velocity fed forward is at most this many heights per second (a run: 3.4 m/s for
an adult); a faster jump is a step, followed by the spring alone, without overshoot."""
CUT_FRACTION = 0.3
"""A goal jumping more than this fraction of the height in one frame is a cut, not a move."""
GROW_SPEEDUP = 4.0
"""While the frame has to grow (its goal distance exceeds the camera's), the height and the
distance follow this many times faster, so a hand raised quickly is not cut off meanwhile."""
TIME_CONSTANT_S = 0.5
"""Default time for the camera to cover 63 % of a step of its goal."""
_OMEGA_PER_TC = 2.1462
"""``ω·τ`` at which a critically damped step response reaches 63.2 %: ``(1 + x) e⁻ˣ = e⁻¹``."""


@dataclass(frozen=True, slots=True)
class BodyPoints:
    """World positions (metres, scene space) of the body points one frame's framing follows.

    Attributes
    ----------
    root
        The hips (or the character's root): followed horizontally.
    head
        The head joint: followed vertically.
    hands
        Hand joints (any number, may be empty): the frame's top keeps room above them.
    """

    root: Vec3
    head: Vec3
    hands: tuple[Vec3, ...] = ()


def rest_points(heights: FigureHeights) -> BodyPoints:
    """Return approximate body points of ``heights`` standing at rest (no hands).

    The head point is at eye height; prefer :func:`drawable_rest_points` when the skeleton is
    known.
    """
    head_y = heights.eye_y
    root = (heights.center_x, heights.hips_y, heights.center_z)
    return BodyPoints(root=root, head=(heights.center_x, head_y, heights.center_z), hands=())


def body_points(
    skeleton: Any, globals_: npt.ArrayLike, world: npt.ArrayLike | None = None
) -> BodyPoints | None:
    """Return the body points from a skeleton's global joint matrices.

    Parameters
    ----------
    skeleton
        A :class:`~woz_app.character.skeleton.Skeleton` (its ``humanoid`` map is used:
        ``hips``, ``head`` — else ``neck`` —, ``leftHand``, ``rightHand``).
    globals_
        ``(n_nodes, 4, 4)`` character-space matrices (``skeleton.pose_globals(pose)``, or the
        last deformation's, :attr:`~woz_app.render.character_mesh.CharacterMesh.last_globals`).
    world
        The character's 4×4 world transform (:func:`~woz_app.render.scene.root_matrix` of the
        pose); ``None``: identity.

    A skeleton without a ``hips`` bone (a quadruped) is followed by its first root node with
    children, standing in for hips and head alike.  Returns ``None`` when the matrices do not
    match the skeleton or it has no such node: the caller then keeps the rest framing.
    """
    mats = np.asarray(globals_, dtype=np.float64)
    humanoid = getattr(skeleton, "humanoid", {})
    hips, head = humanoid.get("hips"), humanoid.get("head", humanoid.get("neck"))
    if hips is None:
        hips = head = _root_node(skeleton)
    if head is None:
        head = hips
    if hips is None or head is None or mats.ndim != 3 or mats.shape[1:] != (4, 4):
        return None
    n_nodes = getattr(skeleton, "n_nodes", None)
    if (n_nodes is not None and len(mats) != n_nodes) or max(int(hips), int(head)) >= len(mats):
        return None
    m = np.eye(4) if world is None else np.asarray(world, dtype=np.float64)

    def point(node: int) -> Vec3:
        p = m[:3, :3] @ mats[node, :3, 3] + m[:3, 3]
        return (float(p[0]), float(p[1]), float(p[2]))

    hands = tuple(
        point(int(humanoid[name]))
        for name in ("leftHand", "rightHand")
        if name in humanoid and int(humanoid[name]) < len(mats)
    )
    return BodyPoints(root=point(int(hips)), head=point(int(head)), hands=hands)


def _root_node(skeleton: Any) -> int | None:
    parents = np.asarray(getattr(skeleton, "parents", ()), dtype=np.intp).reshape(-1)
    for node in np.flatnonzero(parents == -1):
        if np.any(parents == node):
            return int(node)
    return None


def posed_camera(
    drawable: object,
    heights: FigureHeights,
    framing: Framing | str,
    pose: Any,
    *,
    yaw_deg: float = 0.0,
    aspect: float = 4.0 / 3.0,
) -> OrbitCamera:
    """Return the framing's camera settled on ``pose`` as ``drawable`` last drew it.

    What a :class:`FramingTracker` shows once it has caught up with a character holding
    ``pose`` (one frame of ``woz-app render``: the character where its clip has carried it,
    a raised hand in frame).
    """
    rest = drawable_rest_points(drawable)
    tracker = FramingTracker(heights, framing, rest=rest, yaw_deg=yaw_deg, aspect=aspect)
    return tracker.update(0.0, drawable_points(drawable, pose, tracker.rest))


def view_warning(
    camera: OrbitCamera,
    heights: FigureHeights,
    framing: Framing | str,
    world: npt.ArrayLike | None = None,
    *,
    aspect: float,
) -> str | None:
    """Return a warning when nothing of the character's bounds is in ``camera``'s view.

    ``world``: the character's 4×4 world transform (the pose's root); ``None``: identity.
    ``None`` is returned when some of it may be seen (:func:`~woz_app.render.framing.box_in_view`).
    """
    if box_in_view(camera, character_box(heights, world), aspect=aspect):
        return None
    return (
        f"nothing of the character is in view in the {Framing(framing).value} framing: it may "
        "be far from the origin, or its size or units may be wrong (see `woz-app inspect`)"
    )


def drawable_rest_points(drawable: object) -> BodyPoints | None:
    """Return the body points of a drawable's character at rest (``None``: no skeleton)."""
    from woz_app.motion import Pose

    skeleton = getattr(getattr(drawable, "character", None), "skeleton", None)
    if skeleton is None:
        return None
    return body_points(skeleton, skeleton.pose_globals(Pose.empty()))


def drawable_points(drawable: object, pose: Any, rest: BodyPoints | None) -> BodyPoints | None:
    """Return the body points of ``pose`` as ``drawable`` last drew it (after ``update``).

    A drawable with ``last_globals`` (a :class:`~woz_app.render.character_mesh.CharacterMesh`)
    gives its last deformation's joints (nothing recomputed) placed at the pose's root; any
    other drawable gives ``rest`` moved by the pose's root position.  ``None`` when neither is
    known.
    """
    from woz_app.render.scene import root_matrix

    world = root_matrix(pose)
    skeleton = getattr(getattr(drawable, "character", None), "skeleton", None)
    mats = getattr(drawable, "last_globals", None)
    if skeleton is not None and mats is not None:
        return body_points(skeleton, mats, world)
    if rest is None:
        return None
    shift = world[:3, 3]

    def moved(p: Vec3) -> Vec3:
        return (p[0] + float(shift[0]), p[1] + float(shift[1]), p[2] + float(shift[2]))

    return BodyPoints(moved(rest.root), moved(rest.head), tuple(moved(p) for p in rest.hands))


class FramingTracker:
    """Move a default framing's camera with the character (see the module docstring).

    Parameters
    ----------
    heights
        The character at rest (what the framing is computed from).
    framing
        ``conversation`` or ``full``.
    rest
        The body points at rest that the goal's displacement is measured from (default
        :func:`rest_points` of ``heights``; pass the rest pose's :func:`body_points` when the
        skeleton is known, so that standing still means no displacement).
    yaw_deg, aspect, yfov_deg
        As :func:`~woz_app.render.framing.framing_camera`.
    time_constant_s
        Time for the camera to cover 63 % of a step of its goal (> 0).
    dead_zone_m
        Movement ignored, metres (default :data:`DEAD_ZONE_FRACTION` of the height; ≥ 0).

    Raises
    ------
    ValueError
        An unknown framing, a non-positive time constant or a negative dead zone.
    """

    def __init__(
        self,
        heights: FigureHeights,
        framing: Framing | str = Framing.CONVERSATION,
        *,
        rest: BodyPoints | None = None,
        yaw_deg: float = 0.0,
        aspect: float = 4.0 / 3.0,
        yfov_deg: float = YFOV_DEG,
        time_constant_s: float = TIME_CONSTANT_S,
        dead_zone_m: float | None = None,
    ) -> None:
        if not (math.isfinite(time_constant_s) and time_constant_s > 0.0):
            raise ValueError(f"time_constant_s must be > 0, got {time_constant_s}")
        self.heights = heights
        self.framing = effective_framing(heights, framing)
        self.rest = rest if rest is not None else rest_points(heights)
        self.yaw_deg = float(yaw_deg)
        self.aspect = float(aspect)
        self.yfov_deg = float(yfov_deg)
        self.time_constant_s = float(time_constant_s)
        h = heights.height_m
        dz = DEAD_ZONE_FRACTION * h if dead_zone_m is None else float(dead_zone_m)
        if not (math.isfinite(dz) and dz >= 0.0):
            raise ValueError(f"dead_zone_m must be >= 0, got {dead_zone_m}")
        self.dead_zone_m = dz
        self._omega = _OMEGA_PER_TC / self.time_constant_s
        self._rest_lo, self._rest_hi = framed_span(heights, self.framing)
        self._held = np.zeros(3)  # body displacement (dx, dy, dz) beyond the dead zone
        self._raise = 0.0  # how far the top rises for a hand, metres
        self._state = self._params(self._held, 0.0)
        self._velocity = np.zeros(4)
        self._goal_velocity = np.zeros(4)
        self._goal = self._state.copy()
        self._t: float | None = None

    # ------------------------------------------------------------------ public
    @property
    def camera(self) -> OrbitCamera:
        """The camera now (the rest framing before the first :meth:`update`)."""
        return self._camera(self._state)

    @property
    def goal(self) -> OrbitCamera:
        """The camera the tracker is heading for."""
        return self._camera(self._goal)

    def set_view(self, *, aspect: float | None = None, yaw_deg: float | None = None) -> None:
        """Change the view's aspect ratio or the orbit angle (applies from the next frame)."""
        if aspect is not None and aspect > 0.0:
            self.aspect = float(aspect)
        if yaw_deg is not None:
            self.yaw_deg = float(yaw_deg)

    def reset(self) -> None:
        """Forget the motion: back at the rest framing, the next update starts afresh."""
        self._held = np.zeros(3)
        self._raise = 0.0
        self._state = self._params(self._held, 0.0)
        self._goal = self._state.copy()
        self._velocity[:] = 0.0
        self._goal_velocity[:] = 0.0
        self._t = None

    def update(self, t: float, points: BodyPoints | None) -> OrbitCamera:
        """Advance to frame time ``t`` (seconds) with this frame's body points; return the camera.

        ``points`` ``None`` keeps the last goal.  The first update, and one at a time earlier
        than the last, starts at the goal without moving towards it; a non-finite time or
        point is ignored (the camera stays).
        """
        if not math.isfinite(t):
            return self.camera
        goal = self._goal if points is None else self._goal_for(points)
        if goal is None:
            return self.camera
        if self._t is None or t < self._t:
            self._state, self._goal = goal.copy(), goal.copy()
            self._velocity[:] = 0.0
            self._goal_velocity[:] = 0.0
            self._t = t
            return self.camera
        dt = t - self._t
        self._t = t
        if dt <= 0.0:
            self._goal = goal
            return self.camera
        step = goal - self._goal
        if float(np.linalg.norm(step[:3])) > CUT_FRACTION * self.heights.height_m:
            self._goal_velocity[:] = 0.0
        else:  # the goal's velocity (at most a run's), smoothed over a quarter time constant
            velocity = step / dt
            speed = float(np.linalg.norm(velocity))
            top = MAX_FOLLOW_SPEED * self.heights.height_m
            if speed > top:
                velocity *= top / speed
            alpha = 1.0 - math.exp(-dt / (0.25 * self.time_constant_s))
            self._goal_velocity += alpha * (velocity - self._goal_velocity)
        self._state, self._velocity = self._spring(dt)
        self._goal = goal
        return self.camera

    # ------------------------------------------------------------------ internals
    def _goal_for(self, points: BodyPoints) -> FloatArray | None:
        try:
            root = np.asarray(points.root, dtype=np.float64).reshape(3)
            head = np.asarray(points.head, dtype=np.float64).reshape(3)
            hands = np.asarray(points.hands, dtype=np.float64).reshape(-1, 3)
        except ValueError:
            return None
        if not (np.isfinite(root).all() and np.isfinite(head).all() and np.isfinite(hands).all()):
            return None
        rest_root = np.asarray(self.rest.root)
        rest_head = np.asarray(self.rest.head)
        raw = np.array([root[0] - rest_root[0], head[1] - rest_head[1], root[2] - rest_root[2]])
        off = raw - self._held
        dist = float(np.linalg.norm(off))
        if dist > self.dead_zone_m:  # a leash: the held displacement trails by the dead zone
            self._held = self._held + off * (1.0 - self.dead_zone_m / dist)
        h = self.heights.height_m
        top = self._rest_hi + self._held[1]
        need = float(hands[:, 1].max()) + HAND_HEADROOM * h if len(hands) else -math.inf
        lift = max(0.0, need - top)
        if abs(lift - self._raise) > self.dead_zone_m or lift == 0.0:
            self._raise = lift
        return self._params(self._held, self._raise)

    def _params(self, held: FloatArray, lift: float) -> FloatArray:
        """``(target x, y, z, distance)`` of the framing displaced by ``held``, top raised."""
        cam = self._span(held, lift)
        return np.array([*cam.target, cam.distance_m], dtype=np.float64)

    def _span(self, held: FloatArray, lift: float) -> OrbitCamera:
        h = self.heights
        lo = self._rest_lo + (held[1] if self.framing is Framing.CONVERSATION else 0.0)
        hi = self._rest_hi + held[1] + lift
        lo = min(lo, hi - MARGIN_FRACTION * h.height_m)
        return span_camera(
            lo,
            hi,
            (h.center_x + held[0], h.center_z + held[2]),
            self.framing,
            width_m=h.width_m,
            size_m=h.height_m,
            half_xz=(h.half_x, h.half_z),
            upright=h.has_head,
            yaw_deg=self.yaw_deg,
            aspect=self.aspect,
            yfov_deg=self.yfov_deg,
        )

    def _camera(self, params: FloatArray) -> OrbitCamera:
        base = self._span(np.zeros(3), 0.0)
        x, y, z, d = (float(v) for v in params)
        return replace(base, target=(x, y, z), distance_m=d)

    def _spring(self, dt: float) -> tuple[FloatArray, FloatArray]:
        """One exact step of a critically damped spring after a goal moving steadily.

        Solved in a frame that moves from the last goal at the fed-forward velocity, where
        the error decays as ``(e₀ + (ė₀ + ω e₀) t) e^{−ωt}``; what the new goal differs from
        that frame's end is the next step's error.
        """
        w = np.full(4, self._omega)
        if self._goal[3] > self._state[3]:  # the frame must grow (a hand going up): hurry
            w[[1, 3]] *= GROW_SPEEDUP
        decay = np.exp(-w * dt)
        err = self._state - self._goal
        rel = self._velocity - self._goal_velocity
        tmp = (rel + w * err) * dt
        err = (err + tmp) * decay
        rel = (rel - w * tmp) * decay
        return self._goal + self._goal_velocity * dt + err, self._goal_velocity + rel
