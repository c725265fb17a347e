"""``hexapod view``: play a result file back in the browser viewer, or write it as one HTML page."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from hexapod.cli import _files

#: The viewer's default address (``hexapod.viewer.server.LOOPBACK_HOST``, which a test holds
#: equal), spelt out so that building the parser does not import meshcat.
LOOPBACK_HOST = "127.0.0.1"


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hexapod view``."""
    parser = subparsers.add_parser(
        "view",
        help="show a result file in the meshcat browser viewer (or write a standalone page)",
        description="Play estimated TCP poses back on the machine, with the 2σ TCP ellipsoid, "
        "the tool-axis tilt cone and, with --reference, a translucent ghost at the reference "
        "pose. Serves on 127.0.0.1 and prints the URL (Ctrl-C stops the server), or with "
        "--html writes one self-contained page and exits.",
    )
    parser.add_argument("results", type=Path, help="result file (.csv/.npz) of `hexapod estimate`")
    parser.add_argument("--reference", type=Path, default=None,
                        help="recording with ref_x..ref_qw columns, or another result file")
    parser.add_argument("--html", type=Path, default=None, help="write this page instead of serving")
    parser.add_argument("--urdf", type=Path, default=None, help="machine URDF (default: shipped)")
    parser.add_argument("--fps", type=float, default=30.0, help="animation frames per second")
    parser.add_argument("--speed", type=float, default=1.0,
                        help="recording seconds per second of animation")
    parser.add_argument("--host", default=LOOPBACK_HOST,
                        help=f"address to serve on (default {LOOPBACK_HOST}: this machine only)")
    parser.add_argument("--port", type=int, default=None, help="web port (default: first free from 7000)")
    parser.add_argument("--allow-remote", action="store_true",
                        help="allow a non-loopback --host; anyone who reaches it can see the scene")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Load the files, build the animation, then serve it or write the page."""
    if args.html is not None:
        _files.check_output_file(args.html, option="--html", suffixes=(".html", ".htm"),
                                 inputs=(args.results, args.reference, args.urdf))
    from hexapod.model import Hexapod
    from hexapod.viewer import Viewer
    from hexapod.viewer.playback import animate, load_playback

    hexapod = Hexapod.from_urdf(args.urdf) if args.urdf is not None else Hexapod.default()
    playback = load_playback(args.results, args.reference, geometry=hexapod.geometry)
    for note in playback.notes:
        print(f"note: {note}")
    with Viewer(hexapod, host=args.host, port=args.port, allow_remote=args.allow_remote) as viewer:
        frames, unreachable = animate(viewer, playback, fps=args.fps, speed=args.speed)
        print(f"{frames} animation frames from {len(playback)} samples "
              f"({playback.t[0]:.3f} .. {playback.t[-1]:.3f} s)")
        if unreachable:
            print(f"note: {unreachable} frame(s) unreachable; the viewer held the last good pose")
        if args.html is not None:
            path = viewer.save_html(args.html)
            print(f"wrote {path}")
            return 0
        try:
            # Inside the try: a Ctrl-C right after the URL is printed is still a clean stop.
            print(f"viewer at {viewer.url}  (open Controls > Animations for the time slider; "
                  f"Ctrl-C stops)", flush=True)
            while viewer.server.running:
                time.sleep(0.5)
        except KeyboardInterrupt:
            print("stopped")
            return 0
    print("viewer: the server stopped unexpectedly")
    return 1
