"""Microseconds per :meth:`SpringBoneStage.apply` call (not a test: ``python -m`` it).

    .venv/bin/python -m tests.character.spring_bench

Rigs from :func:`tests.character.spring_fixtures.hair_rig` (chains × joints), with and without
two colliders every chain collides with, the head moving sinusoidally (0.2 m at 1 Hz), sampled
3 s at 30, 60 and 90 Hz; the best of five runs is printed.
"""

from __future__ import annotations

import math
import time

from tests.character.spring_fixtures import hair_rig
from woz_app.character.spring_bones import Collider
from woz_app.character.spring_stage import SpringBoneStage
from woz_app.motion.pose import Pose


def bench(chains: int, joints: int, colliders: bool, rate: int) -> float:
    """Return the best µs per call over five runs of 3 s sampled at ``rate`` Hz."""
    cols = (
        (Collider(1, (0.0, 0.0, 0.0), 0.08), Collider(0, (0.0, 0.0, 0.1), 0.05, (0.0, 0.0, -0.1)))
        if colliders
        else ()
    )
    character = hair_rig(
        chains=chains,
        joints=joints,
        stiffness=0.5,
        gravity_power=1.0,
        hit_radius=0.01,
        colliders=cols,
    )
    stage = SpringBoneStage(character)
    layout = Pose.empty().layout.extended(stage.channels()[0])
    poses = [
        Pose.from_channels(
            root_position=(0.2 * math.sin(2 * math.pi * i / rate), 0, 0), layout=layout
        )
        for i in range(3 * rate)
    ]
    best = math.inf
    for _ in range(5):
        stage.reset()
        start = time.perf_counter()
        for i, pose in enumerate(poses):
            stage.apply(pose, i / rate)
        best = min(best, (time.perf_counter() - start) / len(poses) * 1e6)
    return best


def main() -> None:
    """Print the table."""
    print("chains x joints  colliders   30 Hz   60 Hz   90 Hz  (µs per call)")
    for chains, joints in ((3, 5), (30, 5), (30, 8)):
        for colliders in (False, True):
            row = [bench(chains, joints, colliders, rate) for rate in (30, 60, 90)]
            print(
                f"{chains:6d} x {joints:<6d} {'yes' if colliders else 'no':>9} "
                + " ".join(f"{v:7.0f}" for v in row)
            )


if __name__ == "__main__":
    main()
