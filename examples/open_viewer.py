"""Open the browser viewer on a trajectory: machine, 2σ TCP ellipsoid, tilt cone, reference ghost.

What is drawn (all in the base frame): the machine at each estimated TCP pose
``T_est`` (legs from inverse kinematics); the ellipsoid ``{ξ_p : ξ_pᵀ Σ_pp⁻¹ ξ_p
≤ 2²}`` of the position block of the pose covariance (``T_true = T_est ·
exp6(ξ)``, ``ξ ~ N(0, Σ)``, local ``[linear, angular]``), magnified by a
round factor written in the legend; the cone of tool-axis tilt from the
``(ω_x, ω_y)`` block; a translucent ghost at the reference pose and a dot at
``T_est · (k · (T_est⁻¹ p_ref))`` — the TCP error magnified by the same ``k``,
so it lies inside the ellipsoid about 74 % of the time (χ²₃ at 2σ) when the
covariance is right. Struts are coloured by ``|l_i - L_i(reference)|``.

Without a result file the script makes one: a 50 mm TCP circle around home
as reference, and estimates scattered about it by a fixed illustrative
covariance (σ = 20, 30, 10 µm; 20, 10, 5 µrad).

Run::

    python examples/open_viewer.py                       # writes viewer_demo.html
    python examples/open_viewer.py --serve               # http://127.0.0.1:7000/static/, Ctrl-C stops
    python examples/open_viewer.py res.csv --reference rec.npz --html run.html
    python examples/open_viewer.py res.csv --reference rec.npz --images docs/img  # needs chromium
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from hexapod.io import atomic_write, write_results
from hexapod.model import Hexapod
from hexapod.viewer import Viewer
from hexapod.viewer.browser import screenshot
from hexapod.viewer.playback import animate, load_playback
from kinematics import se3_to_xyzquat, strut_lengths, xyzquat_to_se3

SIGMA = np.array([20e-6, 30e-6, 10e-6, 20e-6, 10e-6, 5e-6])  # [m] and [rad]


def synthetic_results(hexapod: Hexapod, folder: Path, n: int = 200, seed: int = 0) -> tuple[Path, Path]:
    """Write a reference table and a result file scattered about it; return their paths."""
    rng = np.random.default_rng(seed)
    g = hexapod.geometry
    t = np.linspace(0.0, 8.0, n)
    home_tcp = xyzquat_to_se3(g.home_pose) * g.T_platform_tcp
    truth = np.array([se3_to_xyzquat(home_tcp * pin.SE3(np.eye(3), 0.05 * np.array(
        [np.cos(a), np.sin(a), 0.0]))) for a in 2 * np.pi * t / t[-1]])
    xi = rng.normal(size=(n, 6)) * SIGMA
    estimates = np.array([se3_to_xyzquat(xyzquat_to_se3(x) * pin.exp6(-e))
                          for x, e in zip(truth, xi, strict=True)])
    platform = np.array([se3_to_xyzquat(xyzquat_to_se3(x) * g.T_platform_tcp.inverse()) for x in truth])
    lengths = strut_lengths(g.base_anchors, g.platform_anchors, platform) + rng.normal(0, 5e-6, (n, 6))
    results = write_results(folder / "results.csv", t, estimates, np.tile(SIGMA, (n, 1)), lengths,
                            np.zeros(n, dtype=np.int64))
    reference = folder / "reference.csv"
    header = "t,ref_x,ref_y,ref_z,ref_qx,ref_qy,ref_qz,ref_qw"
    with atomic_write(reference) as handle:
        np.savetxt(handle, np.column_stack([t, truth]), delimiter=",", header=header, comments="")
    return results, reference


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", nargs="?", type=Path, help="result file (default: synthetic)")
    parser.add_argument("--reference", type=Path, help="recording or table with ref_x..ref_qw")
    parser.add_argument("--html", type=Path, default=Path("viewer_demo.html"), help="page to write")
    parser.add_argument("--serve", action="store_true", help="serve on 127.0.0.1 until Ctrl-C")
    parser.add_argument("--images", type=Path, help="folder for viewer_home.png, viewer_trajectory.png")
    args = parser.parse_args(argv)

    hexapod = Hexapod.default()
    with tempfile.TemporaryDirectory() as tmp:
        results, reference = args.results, args.reference
        if results is None:
            results, reference = synthetic_results(hexapod, Path(tmp))
        playback = load_playback(results, reference, geometry=hexapod.geometry)
        with Viewer(hexapod) as viewer:
            if args.images is not None:
                args.images.mkdir(parents=True, exist_ok=True)
                viewer.save_html(Path(tmp) / "home.html")
                screenshot(Path(tmp) / "home.html", args.images / "viewer_home.png")
                mid = int(np.flatnonzero(playback.has_pose)[playback.has_pose.sum() // 2])
                viewer.show(playback.poses[mid], covariance=playback.covariances[mid],
                            reference=None if playback.references is None else playback.references[mid])
                if playback.strut_values is not None:
                    viewer.set_strut_values(playback.strut_values[mid], label=playback.residual_label)
                viewer.save_html(Path(tmp) / "mid.html")
                screenshot(Path(tmp) / "mid.html", args.images / "viewer_trajectory.png")
                print(f"wrote {args.images / 'viewer_home.png'} and viewer_trajectory.png "
                      f"(t = {playback.t[mid]:.3f} s)")
            frames, unreachable = animate(viewer, playback)
            print(f"{frames} frames, {unreachable} unreachable; {' '.join(playback.notes)}")
            if args.serve:
                print(f"open {viewer.url} (Controls > Animations > default > play); Ctrl-C stops")
                try:
                    while True:
                        time.sleep(1.0)
                except KeyboardInterrupt:
                    return 0
            print(f"wrote {viewer.save_html(args.html)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
