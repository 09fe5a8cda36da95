"""Measure the desk view's frame time at 640x480 (run under Xvfb or on a desktop).

    xvfb-run -a -s "-screen 0 1280x1024x24 +extension GLX" .venv/bin/python \
        scripts/measure_desk_frame.py [--seconds 5] [--size 640x480]

Prints the paintGL time with ``glFinish`` (the whole frame incl. rasterisation), the motion
sampling time and the frame rate actually reached.  A measurement, not a test.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from woz_app.app import DeskOptions, build_desk


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--size", default="640x480")
    parser.add_argument(
        "--samples",
        type=int,
        default=None,
        help="MSAA samples of the GL widget (default: the desk's choice)",
    )
    parser.add_argument(
        "--shadows", choices=("auto", "on", "off"), default="auto", help="key-light shadows"
    )
    parser.add_argument("--framing", choices=("conversation", "full"), default="conversation")
    parser.add_argument("--character", type=Path, default=None)
    args = parser.parse_args()
    from woz_app.render import ensure_gl_platform

    ensure_gl_platform(qt=True)
    from woz_app.app import prepare_qt

    qapp = prepare_qt([], gl_samples=args.samples)
    width, height = (int(v) for v in args.size.split("x"))
    with tempfile.TemporaryDirectory() as tmp:
        desk = build_desk(
            DeskOptions(sessions_dir=Path(tmp), framing=args.framing, character=args.character)
        )
        view = desk.window.view
        view.setFixedSize(width, height)
        desk.window.show()
        desk.loop.start()
        app = desk.app
        end = time.perf_counter() + 1.0
        while time.perf_counter() < end:  # warm-up
            app.processEvents()
        renderer = view._renderer
        if renderer is None:
            raise SystemExit(f"view failed: {view.failure}")
        renderer.finish = True
        from pyrender.constants import RenderFlags

        if args.shadows != "auto":
            on = args.shadows == "on"
            renderer.flags = RenderFlags.SHADOWS_DIRECTIONAL if on else RenderFlags.NONE
        shadows = bool(renderer.flags & RenderFlags.SHADOWS_DIRECTIONAL)
        draw_ms: list[float] = []
        sample_ms: list[float] = []
        deform_ms: list[float] = []
        drawable = view._scene.drawable if view._scene is not None else None
        frames0, start = view.stats.summary().frames, time.perf_counter()
        last = None
        end = start + args.seconds
        while time.perf_counter() < end:
            app.processEvents()
            if renderer.last_render_ms != last:
                last = renderer.last_render_ms
                draw_ms.append(last)
                sample_ms.append(desk.loop.sample_ms)
                deform_ms.append(float(getattr(drawable, "deform_ms", 0.0)))
        elapsed = time.perf_counter() - start
        desk.close()
    q = statistics.quantiles(draw_ms, n=100)
    print(
        f"view {width}x{height}, {view.samples}x MSAA, shadows {'on' if shadows else 'off'}, "
        f"{args.framing} framing, {len(draw_ms)} frames in {elapsed:.1f} s "
        f"({len(draw_ms) / elapsed:.1f} fps reached; timer {desk.loop._timer.interval()} ms)"
    )
    print(
        f"draw (paintGL + glFinish): p50 {statistics.median(draw_ms):.2f} ms, "
        f"p99 {q[98]:.2f} ms; motion sample p50 {statistics.median(sample_ms):.3f} ms"
    )
    print(
        f"of which CPU deformation p50 {statistics.median(deform_ms):.2f} ms "
        f"({type(drawable).__name__})"
    )
    del frames0, qapp


if __name__ == "__main__":
    main()
