"""Principal components of clips in log-map space, and the :class:`PCA` motion.

After Piavca's ``EigenMotion``: the clips are sampled (default 20 Hz); each joint rotation is
mapped to the tangent space at that joint's Karcher mean (``log(mean⁻¹ · q)``, a rotation vector
in radians) and morph weights are taken as they are; the frames' covariance is decomposed and
the leading components kept.  A pose is then ``exp(mean + Σ wᵢ·σᵢ·PCᵢ)``: component weights are
in **standard deviations** of the training data (``w = 1`` is one σ along that component), so
weights of about ``±3`` span the clips' range.  The root is not analysed (PCA poses leave it
undefined, so it falls through combinators).

Constructor keywords (XML attributes map onto them)
---------------------------------------------------
``PCAModel.fit(clips, *, components=None, variance=None, rate=20.0)``
    ``clips``: motions (finite durations) or :class:`~woz_app.motion.clip.ClipData`;
    ``components``: how many to keep; ``variance``: keep the fewest components explaining
    this fraction of the variance (``0 < variance <= 1``; default 0.95 when neither is given).
``PCA(model, weights=(), *, duration=None, layout=None, name=None)``
    ``weights``: numbers or signals, one per component (missing ones are 0, extra ones an
    error), or a single vector signal (extra components ignored).  ``duration``: default
    the longest weight signal's (``inf`` when every weight is a constant).  Random access
    when the weight signals are.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from woz_app.motion import quat
from woz_app.motion.arrays import IndexArray
from woz_app.motion.base import Motion
from woz_app.motion.clip import ClipData
from woz_app.motion.errors import MotionError
from woz_app.motion.keyframes import Keyframes
from woz_app.motion.params import Random
from woz_app.motion.pose import BoolArray, ChannelLayout, FloatArray, Pose
from woz_app.motion.signals import Signal, SignalLike, as_signal

__all__ = ["PCA", "PCAModel", "karcher_mean", "sample_frames"]


def karcher_mean(q: FloatArray, iterations: int = 16, tol: float = 1e-10) -> FloatArray:
    """Karcher (geodesic) mean of unit quaternions ``(n, 4)`` → ``(4,)``.

    Starts from the normalised hemisphere-aligned arithmetic mean and iterates
    ``m ← m · exp(mean(log(m⁻¹ · qᵢ)))``.
    """
    aligned = quat.align(q, np.broadcast_to(q[0], q.shape))
    mean = quat.normalize(aligned.mean(axis=0))
    for _ in range(iterations):
        delta = quat.log(quat.mul(quat.conj(mean)[None], aligned)).mean(axis=0)
        mean = quat.normalize(quat.mul(mean, quat.exp(delta)))
        if float(np.max(np.abs(delta))) < tol:
            break
    return mean


def sample_frames(
    motions: Sequence[Motion], rate: float
) -> tuple[ChannelLayout, list[FloatArray], list[FloatArray], BoolArray, BoolArray]:
    """Sample finite motions on a common layout at ``rate`` Hz (both ends included).

    Returns the layout, per motion ``(F, n_joints, 4)`` rotations and ``(F, n_morphs)``
    weights, and the joint and morph masks of channels defined anywhere.
    """
    if not motions:
        raise MotionError("need at least one clip")
    if not rate > 0:
        raise MotionError(f"sampling rate must be > 0 Hz, got {rate}")
    layout = motions[0].layout
    for m in motions[1:]:
        layout = layout.union(m.layout)
    rots: list[FloatArray] = []
    wts: list[FloatArray] = []
    jmask = np.zeros(layout.n_joints, dtype=bool)
    mmask = np.zeros(layout.n_morphs, dtype=bool)
    for m in motions:
        if not math.isfinite(m.duration):
            raise MotionError(f"{m!r}: clips for analysis need a finite duration")
        n = max(2, math.floor(m.duration * rate + 1e-9) + 1)
        times = np.linspace(0.0, m.duration, n)
        r = np.empty((n, layout.n_joints, 4))
        w = np.empty((n, layout.n_morphs))
        for i, t in enumerate(times):
            p = m.sample(float(t)).with_layout(layout)
            r[i] = p.rotations
            w[i] = p.weights
            jmask |= p.joint_mask
            mmask |= p.morph_mask
        rots.append(r)
        wts.append(w)
    return layout, rots, wts, jmask, mmask


def _as_motions(clips: Sequence[Motion | ClipData]) -> list[Motion]:
    return [c if isinstance(c, Motion) else Keyframes(c) for c in clips]


@dataclass(frozen=True, eq=False)
class PCAModel:
    """A principal-component analysis of clips (see the module docstring).

    Attributes
    ----------
    layout
        Channel layout of the analysed clips.
    joints, morphs
        Layout indices of the analysed joints and morphs.
    mean_rotations
        ``(len(joints), 4)`` per-joint Karcher means.
    mean
        ``(d,)`` mean of the tangent-space data (``d = 3·len(joints) + len(morphs)``).
    components
        ``(k, d)`` orthonormal principal directions, by decreasing variance.
    stddev
        ``(k,)`` standard deviation along each component.
    explained
        ``(k,)`` fraction of the total variance each component explains.
    """

    layout: ChannelLayout
    joints: IndexArray
    morphs: IndexArray
    mean_rotations: FloatArray
    mean: FloatArray
    components: FloatArray
    stddev: FloatArray
    explained: FloatArray

    @classmethod
    def fit(
        cls,
        clips: Sequence[Motion | ClipData],
        *,
        components: int | None = None,
        variance: float | None = None,
        rate: float = 20.0,
    ) -> PCAModel:
        """Analyse ``clips`` (see the module docstring)."""
        if components is not None and components < 1:
            raise MotionError(f"PCA: components must be >= 1, got {components}")
        if variance is not None and not 0.0 < variance <= 1.0:
            raise MotionError(f"PCA: variance must be in (0, 1], got {variance}")
        layout, rots, wts, jmask, mmask = sample_frames(_as_motions(clips), rate)
        joints: IndexArray = np.flatnonzero(jmask).astype(np.intp)
        morphs: IndexArray = np.flatnonzero(mmask).astype(np.intp)
        if joints.size == 0 and morphs.size == 0:
            raise MotionError("PCA: the clips define no joints or morphs")
        all_rot = np.concatenate(rots)[:, joints]  # (F, J, 4)
        all_w = np.concatenate(wts)[:, morphs]  # (F, M)
        frames = all_rot.shape[0]
        means = np.array([karcher_mean(all_rot[:, j]) for j in range(joints.size)]).reshape(-1, 4)
        data = np.empty((frames, 3 * joints.size + morphs.size))
        for j in range(joints.size):
            rel = quat.mul(np.broadcast_to(quat.conj(means[j]), (frames, 4)), all_rot[:, j])
            data[:, 3 * j : 3 * j + 3] = quat.log(rel)
        data[:, 3 * joints.size :] = all_w
        mu = data.mean(axis=0)
        _, s, vt = np.linalg.svd(data - mu, full_matrices=False)
        var = s**2 / max(1, frames - 1)
        total = float(var.sum())
        frac = var / total if total > 0 else np.zeros_like(var)
        keep = int(np.count_nonzero(var > 1e-12 * max(total, 1e-300))) or 1
        if components is not None:
            keep = min(keep, components)
        else:
            target = 0.95 if variance is None else variance
            keep = min(keep, int(np.searchsorted(np.cumsum(frac), target - 1e-12)) + 1)
        return cls(
            layout=layout,
            joints=joints,
            morphs=morphs,
            mean_rotations=means,
            mean=mu,
            components=vt[:keep].copy(),
            stddev=np.sqrt(var[:keep]),
            explained=frac[:keep],
        )

    @property
    def n_components(self) -> int:
        """Number of components kept."""
        return int(self.components.shape[0])

    def project(self, pose: Pose) -> FloatArray:
        """Component weights ``(k,)`` (in standard deviations) that best approximate ``pose``."""
        p = pose.with_layout(self.layout) if pose.layout != self.layout else pose
        x = np.empty(self.mean.size)
        nj = len(self.joints)
        rel = quat.mul(quat.conj(self.mean_rotations), p.rotations[self.joints])
        x[: 3 * nj] = quat.log(rel).reshape(-1)
        x[3 * nj :] = p.weights[self.morphs]
        coeff = self.components @ (x - self.mean)
        safe = np.where(self.stddev > 0, self.stddev, 1.0)
        out: FloatArray = coeff / safe
        return out

    def reconstruct(self, weights: FloatArray, layout: ChannelLayout | None = None) -> Pose:
        """Return the pose of component ``weights`` (``(k,)``, in σ) on ``layout``."""
        lay = layout or self.layout
        x = self.mean + (weights * self.stddev) @ self.components
        nj = len(self.joints)
        rot = np.zeros((lay.n_joints, 4))
        rot[:, 3] = 1.0
        jmask = np.zeros(lay.n_joints, dtype=bool)
        w = np.zeros(lay.n_morphs)
        mmask = np.zeros(lay.n_morphs, dtype=bool)
        jidx = self._indices(lay, "joints")
        midx = self._indices(lay, "morphs")
        if nj:
            rot[jidx] = quat.mul(self.mean_rotations, quat.exp(x[: 3 * nj].reshape(nj, 3)))
            jmask[jidx] = True
        w[midx] = x[3 * nj :]
        mmask[midx] = True
        return Pose(lay, rot, jmask, w, mmask)

    def _indices(self, layout: ChannelLayout, kind: str) -> IndexArray:
        if layout is self.layout:
            return self.joints if kind == "joints" else self.morphs
        if kind == "joints":
            names = [self.layout.joints[i] for i in self.joints]
            return np.array([layout.joint_index[n] for n in names], dtype=np.intp)
        names = [self.layout.morphs[i] for i in self.morphs]
        return np.array([layout.morph_index[n] for n in names], dtype=np.intp)


class PCA(Motion):
    """A pose from principal-component weights (see the module docstring).

    Parameters
    ----------
    model
        The analysis (:meth:`PCAModel.fit`).
    weights
        Numbers, distributions or signals, one per component (fewer: the rest are 0), or one
        vector signal whose components are the weights.
    duration
        Seconds; default the longest weight signal's, ``inf`` when all are constants.
    layout
        Channel layout (default the model's).
    name
        Motion name.
    """

    def __init__(
        self,
        model: PCAModel,
        weights: Sequence[SignalLike | Random] | Signal = (),
        *,
        duration: float | None = None,
        layout: ChannelLayout | None = None,
        name: str | None = None,
    ) -> None:
        self._vector: Signal | None = None
        if isinstance(weights, Signal):
            self._vector = weights
            weights = ()
        if len(weights) > model.n_components:
            raise MotionError(
                f"PCA: {len(weights)} weights given but the analysis kept "
                f"{model.n_components} component(s)"
            )
        self.model = model
        self.name = name
        self.layout = (layout or model.layout).union(model.layout)
        self.weights: tuple[Signal, ...] = tuple(as_signal(w) for w in weights)
        if duration is None:
            finite = [s.duration for s in self.signals if s.constant is None]
            duration = max(finite) if finite else math.inf
        if not duration >= 0:
            raise MotionError(f"PCA: duration must be >= 0, got {duration}")
        self._duration = float(duration)
        self._w = np.zeros(model.n_components)

    @property
    def signals(self) -> Sequence[Signal]:
        """The weight signals."""
        return self.weights if self._vector is None else (self._vector,)

    @property
    def duration(self) -> float:
        """Seconds (see the class docstring)."""
        return self._duration

    def sample(self, t: float) -> Pose:
        """Return the pose of the weights at ``t``."""
        w = self._w.copy()
        if self._vector is not None:
            v = np.asarray(self._vector.sample(t), dtype=np.float64).reshape(-1)
            n = min(v.size, w.size)
            w[:n] = v[:n]
        for i, s in enumerate(self.weights):
            w[i] = s.value(t)
        return self.model.reconstruct(w, self.layout)
