"""Infer VRM humanoid bones from a skeleton's shape when its joint names say nothing.

:func:`infer_structure` reads only the hierarchy (parent index per joint) and the rest
positions (``(n, 3)``, any unit, **Y up**), and returns bone → joint index:

* **hips**: the root-most joint with at least three child subtrees of which two reach well
  below it (the legs, by more than 20 % of the skeleton's height) and one well above it (the
  spine);
* **spine chain**: from the hips, the child whose subtree reaches highest, followed up to the
  joint the arms branch from; those joints become ``spine``, ``chest``, …, ``upperChest`` as
  :func:`~woz_app.character.humanoid.guess_humanoid` does with spine names;
* **neck / head**: above the arm branch, the chain to the top; the neck is its first joint,
  the head the first later joint with two or more children (eyes, jaw), else the last joint,
  unless that last one is a leaf more than 1.5 times as far from its parent as the neck
  segment is long (a "head top" end marker), when the head is the joint below it;
* **arms**: the two spine branches that reach farthest sideways, one on each side; a chain is
  followed while single-child, through the farther-reaching child at a fork, and ends at the
  hand (a joint with three or more children, a leaf, or a fork whose remaining reach is under
  0.6 of the previous segment); hand, lower arm, upper arm and (if present) shoulder are the
  last four joints;
* **legs**: the two hip subtrees reaching lowest; along the chain to the lowest leaf, the
  upper leg starts the pair of consecutive segments with the greatest summed length (thigh +
  shin), then lower leg, foot and (optional) toes;
* **fingers**: only for a hand with exactly five child chains: the thumb is the chain whose
  direction from the hand deviates most from the forearm's, the other four are index, middle,
  ring and little from front to back; three joints each.

Sides: the character's left is +X when it faces +Z.  The facing is read from the feet: if
the mean foot → toes (or foot → lowest leaf) direction points to −Z the model faces −Z and
the left side is −X; without toes, +Z is assumed (the glTF / VRM 1.0 convention).

A humanoid needs all of it: hips with two legs (one each side) and a spine that rises more than
it runs forward, two arms off that spine, and a joint above them.  When a candidate hips fails,
the next one down the hierarchy is tried; when none fits (a quadruped, whose spine runs level
and whose front legs hang from the chest rather than reaching sideways; a single chain; a
prop), the result is empty.  Odd hierarchies never raise: cycles and out-of-range parents
end a chain.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

__all__ = ["infer_structure"]

_FINGER_ORDER = ("Index", "Middle", "Ring", "Little")
_FINGER_SEGMENTS = ("Proximal", "Intermediate", "Distal")
_THUMB_SEGMENTS = ("Metacarpal", "Proximal", "Distal")


def infer_structure(parents: Sequence[int], positions: npt.ArrayLike) -> dict[str, int]:
    """Return VRM bone → joint index inferred from the hierarchy and rest positions.

    Parameters
    ----------
    parents
        Parent index per joint, ``-1`` for roots (any order).
    positions
        ``(n, 3)`` rest positions in one frame with Y up (metres or any other unit).

    Returns
    -------
    dict
        Bone name → joint index for the bones the shape reveals; empty when no hips with
        two legs and a spine are found.
    """
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    if pos.shape[0] != len(parents) or not np.all(np.isfinite(pos)):
        return {}
    return _Shape(list(parents), pos).infer()


class _Shape:
    def __init__(self, parents: list[int], pos: npt.NDArray[np.float64]) -> None:
        n = len(parents)
        self.pos = pos
        self.children: list[list[int]] = [[] for _ in range(n)]
        roots: list[int] = []
        for i, p in enumerate(parents):
            if 0 <= p < n and p != i:
                self.children[p].append(i)
            else:
                roots.append(i)
        self.order: list[int] = []  # breadth first: root-most first, each node once
        seen = [False] * n
        for r in roots:
            seen[r] = True
        self.order.extend(roots)
        head = 0
        while head < len(self.order):
            node = self.order[head]
            head += 1
            for c in self.children[node]:
                if not seen[c]:
                    seen[c] = True
                    self.order.append(c)
        self.reached = seen  # a joint on a parent cycle is never reached
        # depth-first preorder: a subtree is one contiguous slice [start, stop)
        pre: list[int] = []
        self.start = [0] * n
        self.stop = [0] * n
        stack: list[tuple[int, bool]] = [(r, False) for r in reversed(roots)]
        while stack:
            node, done = stack.pop()
            if done:
                self.stop[node] = len(pre)
                continue
            self.start[node] = len(pre)
            pre.append(node)
            stack.append((node, True))
            stack.extend((c, False) for c in reversed(self.children[node]) if seen[c])
        self.pre = np.asarray(pre, dtype=np.intp)
        self.lo = pos[:, 1].copy()  # lowest and highest Y over each subtree
        self.hi = pos[:, 1].copy()
        for node in reversed(pre):
            for c in self.children[node]:
                if seen[c]:
                    self.lo[node] = min(self.lo[node], self.lo[c])
                    self.hi[node] = max(self.hi[node], self.hi[c])
        ys = pos[self.order, 1] if self.order else np.zeros(1)
        self.height = float(ys.max() - ys.min()) if n else 0.0
        self.front = 1.0  # +1 when the model faces +Z, -1 when it faces -Z

    # ------------------------------------------------------------------ helpers
    def members(self, node: int) -> npt.NDArray[np.intp]:
        """Return the joints of ``node``'s subtree, ``node`` first."""
        return self.pre[self.start[node] : self.stop[node]]

    def kids(self, node: int) -> list[int]:
        return [c for c in self.children[node] if self.reached[c]]

    def min_y(self, node: int) -> float:
        return float(self.lo[node])

    def max_y(self, node: int) -> float:
        return float(self.hi[node])

    def reach(self, node: int, of: int) -> float:
        """Farthest distance from joint ``of`` to a joint of ``node``'s subtree."""
        d = self.pos[self.members(node)] - self.pos[of]
        return float(np.sqrt((d * d).sum(axis=1)).max())

    def dist(self, a: int, b: int) -> float:
        return float(np.linalg.norm(self.pos[a] - self.pos[b]))

    # ------------------------------------------------------------------ parts
    def infer(self) -> dict[str, int]:
        if self.height <= 0.0:
            return {}
        for hips, up in self.hips_candidates():
            out = self.infer_from(hips, up)
            if out:
                return out
        return {}

    def infer_from(self, hips: int, up: int) -> dict[str, int]:
        """Map the bones below and above ``hips``; ``{}`` unless two arms and two legs fit."""
        out: dict[str, int] = {"hips": hips}
        kids = self.kids(hips)
        legs = sorted((k for k in kids if k != up), key=self.min_y)[:2]
        leg_chains = [self.leg_chain(k) for k in legs]
        self.front = self.facing(leg_chains)
        hx = float(self.pos[hips, 0])
        if not self.spine_and_arms(up, hx, out):
            return {}  # no two arms off the spine: a quadruped's chest, a tail, a prop
        sides = [self.side(chain[-1], hx, self.front) for chain in leg_chains]
        if sorted(sides) != ["left", "right"]:
            return {}
        for side, chain in zip(sides, leg_chains, strict=True):
            self.map_leg(side, chain, out)
        return out if "leftFoot" in out and "rightFoot" in out else {}

    def hips_candidates(self) -> list[tuple[int, int]]:
        """(hips, first spine joint) candidates, root-most first."""
        margin = 0.2 * self.height
        found: list[tuple[int, int]] = []
        for node in self.order:
            kids = self.kids(node)
            if len(kids) < 3:
                continue
            y = float(self.pos[node, 1])
            up = max(kids, key=self.max_y)
            top = self.members(up)[int(np.argmax(self.pos[self.members(up), 1]))]
            rise = float(self.pos[top, 1]) - y
            run = float(np.hypot(*(self.pos[top, [0, 2]] - self.pos[node, [0, 2]])))
            if rise <= margin or rise <= run:
                continue  # nothing stands up above it (a quadruped's spine runs level)
            start = (max(y, float(self.pos[k, 1])) for k in kids if k != up)
            lows = [self.min_y(k) for k in kids if k != up]
            if sum(1 for lo, y0 in zip(lows, start, strict=True) if lo < y0 - margin) >= 2:
                found.append((node, up))
        return found

    def side(self, node: int, centre_x: float, facing: float) -> str:
        dx = (float(self.pos[node, 0]) - centre_x) * facing
        if abs(dx) < 1e-6 * max(self.height, 1e-12):
            return ""
        return "left" if dx > 0 else "right"

    def leg_chain(self, start: int) -> list[int]:
        chain = [start]
        node = start
        while True:
            kids = self.kids(node)
            if not kids:
                return chain
            node = min(kids, key=self.min_y)
            chain.append(node)

    def facing(self, leg_chains: list[list[int]]) -> float:
        dz = 0.0
        for chain in leg_chains:
            k = self.leg_start(chain)
            if k is not None and k + 3 < len(chain):
                dz += float(self.pos[chain[k + 3], 2] - self.pos[chain[k + 2], 2])
        return -1.0 if dz < -1e-3 * self.height else 1.0

    def leg_start(self, chain: list[int]) -> int | None:
        best: int | None = None
        best_len = 0.0
        for k in range(len(chain) - 2):
            length = self.dist(chain[k], chain[k + 1]) + self.dist(chain[k + 1], chain[k + 2])
            if length > best_len + 1e-12:
                best, best_len = k, length
        return best

    def map_leg(self, side: str, chain: list[int], out: dict[str, int]) -> None:
        k = self.leg_start(chain)
        if k is None:
            return
        names = ("UpperLeg", "LowerLeg", "Foot", "Toes")
        for bone, node in zip(names, chain[k : k + 4], strict=False):
            out[side + bone] = node

    def spine_and_arms(self, up: int, hx: float, out: dict[str, int]) -> bool:
        """Map spine, neck, head and arms above the hips; ``False`` without two arms."""
        facing = self.front
        path = [up]  # hips → top, following the highest-reaching child
        node = up
        while kids := self.kids(node):
            node = self.upward(kids, hx)
            path.append(node)
        on_path = set(path)
        lateral = 0.05 * self.height
        best: dict[str, tuple[float, int, int]] = {}  # side → (reach, branch index, root)
        for i, joint in enumerate(path[:-1]):
            for k in self.kids(joint):
                if k in on_path:
                    continue
                xs = (self.pos[self.members(k), 0] - hx) * facing
                far = int(np.argmax(np.abs(xs)))
                extent = float(abs(xs[far]))
                if extent < lateral:
                    continue
                side = "left" if xs[far] > 0 else "right"
                if side not in best or extent > best[side][0]:
                    best[side] = (extent, i, k)
        if len(best) != 2:
            return False
        branch = max(best["left"][1], best["right"][1])
        for side in ("left", "right"):
            if not self.map_arm(side, best[side][2], out):
                return False
        trunk = path[: branch + 1]
        free = ["spine", "chest", "upperChest"]
        chosen = [*trunk[: len(free) - 1], trunk[-1]] if len(trunk) >= len(free) else trunk
        for bone, joint in zip(free, chosen, strict=False):
            out[bone] = joint
        top = path[branch + 1 :]
        if not top:
            return False  # nothing above the arms: no head
        if len(top) == 1:
            out["head"] = top[0]
            return True
        out["neck"] = top[0]
        head = next((j for j in top[1:] if len(self.kids(j)) >= 2), None)
        if head is None:
            head = top[-1]
            neck_len = self.dist(top[0], top[1])
            if len(top) >= 3 and self.dist(top[-2], top[-1]) > 1.5 * neck_len:
                head = top[-2]
        out["head"] = head
        return True

    def upward(self, kids: list[int], centre_x: float) -> int:
        """Return the child leading up the spine.

        The highest-reaching child; ties (within 5 % of the height) go to the most central
        subtree.
        """
        best = max(self.max_y(k) for k in kids)
        near = [k for k in kids if self.max_y(k) >= best - 0.05 * self.height]

        def spread(k: int) -> float:
            return float(np.abs(self.pos[self.members(k), 0] - centre_x).max())

        return min(near, key=spread)

    def map_arm(self, side: str, root: int, out: dict[str, int]) -> bool:
        chain = [root]
        node = root
        last_seg = 0.0
        while True:
            kids = self.kids(node)
            if not kids or len(kids) >= 3:
                break
            if len(kids) == 2 and self.reach(node, node) < 0.6 * last_seg:
                break
            nxt = max(kids, key=lambda k: self.reach(k, node))
            seg = self.dist(node, nxt)
            if seg > 1e-9 * self.height:
                last_seg = seg
            chain.append(nxt)
            node = nxt
        if len(chain) < 3:
            return False
        hand = chain[-1]
        out[side + "Hand"] = hand
        out[side + "LowerArm"] = chain[-2]
        out[side + "UpperArm"] = chain[-3]
        if len(chain) >= 4:
            out[side + "Shoulder"] = chain[-4]
        self.map_fingers(side, chain[-2], hand, out)
        return True

    def map_fingers(self, side: str, elbow: int, hand: int, out: dict[str, int]) -> None:
        kids = self.kids(hand)
        if len(kids) != 5:
            return
        chains: list[list[int]] = []
        for k in kids:
            chain = [k]
            while len(chain) < 3 and len(self.kids(chain[-1])) == 1:
                chain.append(self.kids(chain[-1])[0])
            chains.append(chain)
        arm = self.pos[hand] - self.pos[elbow]
        arm_n = float(np.linalg.norm(arm))
        if arm_n <= 0.0:
            return
        arm = arm / arm_n

        def cosine(chain: list[int]) -> float:
            d = self.pos[chain[-1]] - self.pos[hand]
            norm = float(np.linalg.norm(d))
            return float(d @ arm) / norm if norm > 0.0 else 1.0

        thumb = min(range(5), key=lambda i: cosine(chains[i]))
        others = [c for i, c in enumerate(chains) if i != thumb]
        # front to back along the facing the feet gave
        others.sort(key=lambda c: -float(self.pos[c[0], 2]) * self.front)
        for seg, node in zip(_THUMB_SEGMENTS, chains[thumb], strict=False):
            out[f"{side}Thumb{seg}"] = node
        for finger, chain in zip(_FINGER_ORDER, others, strict=True):
            for seg, node in zip(_FINGER_SEGMENTS, chain, strict=False):
                out[f"{side}{finger}{seg}"] = node
