"""``hexapod demo``: simulate, estimate and report on the default machine.

The embedded default: the default machine, the paper's sensors on all six
struts (each with its own bias, tilt, scale error and mode), the default
circle toolpath (20 mm radius, 100 mm/s) and a fixed seed. Writes into ``--out``:
``recording.csv``, ``poses.csv`` (causal), ``poses_smoothed.csv``,
``errors.png`` (TCP errors vs time, encoder-only and fused with ±2σ bands),
``accuracy.txt`` (the table) and, where the viewer can start, ``viewer.html``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from hexapod.cli import _files

if TYPE_CHECKING:
    import numpy as np

    from hexapod.model import Hexapod
    from hexapod.pipeline.evaluation import Evaluation

DEMO_SEED = 2026
DEMO_TOOLPATH = "circle"


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hexapod demo``."""
    parser = subparsers.add_parser(
        "demo", help="simulate, estimate and report on the default machine",
        description="Simulate the default machine along the default toolpath with the paper's "
        "sensors, estimate the TCP pose, print the accuracy table and write poses, a plot "
        "and the viewer page into --out.")
    parser.add_argument("--out", type=Path, default=Path("demo-output"), help="output folder")
    parser.add_argument("--toolpath", choices=_files.TOOLPATH_NAMES, default=DEMO_TOOLPATH)
    parser.add_argument("--seed", type=_files.nonnegative_int, default=DEMO_SEED,
                        help="seed of the sensor noise (0 <= seed < 2**32)")
    parser.add_argument("--no-viewer", action="store_true", help="skip the viewer page")
    parser.set_defaults(func=run)


def plot_errors(path: Path, t: np.ndarray, reference: np.ndarray, evaluation: Evaluation,
                *, key: str = "fused, causal") -> Path:
    """Write a PNG of the six TCP error components vs time with the fused ±2σ band."""
    import matplotlib
    import numpy as np

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hexapod.io import atomic_write
    from hexapod.pipeline.accuracy import pose_errors

    fused = evaluation.trajectories[key]
    err_enc = pose_errors(evaluation.encoder_poses, reference)
    err_fused = pose_errors(fused.poses, reference)
    sigma = np.sqrt(np.diagonal(fused.covariances, axis1=1, axis2=2))
    names = ("x [µm]", "y [µm]", "z [µm]", "rx [µrad]", "ry [µrad]", "rz [µrad]")
    fig, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
    for j, ax in enumerate(axes.T.ravel()):
        ax.plot(t, 1e6 * err_enc[:, j], color="0.6", lw=0.7, label="encoder only (FK)")
        ax.plot(t, 1e6 * err_fused[:, j], color="C0", lw=0.8, label=key)
        ax.fill_between(t, -2e6 * sigma[:, j], 2e6 * sigma[:, j], color="C0", alpha=0.2,
                        label="fused ±2σ")
        ax.set_ylabel(names[j])
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    axes[0, 0].legend(loc="upper right", fontsize=8)
    fig.suptitle("TCP error (local frame) vs time: reference = twin truth")
    fig.tight_layout()
    try:
        with atomic_write(path, "wb") as handle:
            fig.savefig(handle, dpi=110, format="png")
    finally:
        plt.close(fig)
    return path


def _viewer_page(hexapod: Hexapod, out: Path, poses: Path, recording: Path) -> str:
    from hexapod.errors import HexapodError

    try:
        from hexapod.viewer import Viewer
        from hexapod.viewer.playback import animate, load_playback
    except ImportError as exc:
        return f"viewer not available ({exc})"
    try:
        playback = load_playback(poses, recording, geometry=hexapod.geometry)
        with Viewer(hexapod) as viewer:
            animate(viewer, playback)
            path = viewer.save_html(out / "viewer.html")
        return f"wrote {path}"
    except (HexapodError, OSError, RuntimeError) as exc:
        return f"viewer page skipped: {exc}"


def run(args: argparse.Namespace) -> int:
    """Simulate, estimate, print the table and write the outputs."""
    out: Path = _files.check_output_folder(args.out)
    from hexapod.errors import DataError
    from hexapod.io import atomic_write, write_recording
    from hexapod.model import Hexapod
    from hexapod.pipeline.accuracy import format_table
    from hexapod.pipeline.evaluation import evaluate
    from hexapod.pipeline.settings import EstimatorSettings
    from hexapod.twin.hexapod_twin import simulate_hexapod

    out.mkdir(parents=True, exist_ok=True)
    command = _files.command_line(args)
    hexapod = Hexapod.default()
    print(f"simulating the default machine: toolpath {args.toolpath}, seed {args.seed} ...")
    twin = simulate_hexapod(hexapod, args.toolpath, seed=args.seed)
    rec = twin.recording
    rec_path = write_recording(out / "recording.csv", rec, command=command)
    print(f"wrote {rec_path}: {len(rec)} samples, {rec.t[-1] - rec.t[0]:.2f} s")
    print("identifying each strut's model on the recording, then estimating (causal and "
          "smoothed, with and without coupling) ...")
    evaluation = evaluate(hexapod, rec, smooth=True, ablation=True)
    if evaluation.identification is not None:
        print(evaluation.identification.table())
    if rec.reference is None:
        raise DataError("demo: the simulated recording has no reference")
    table = format_table(evaluation.table)
    print(table)
    with atomic_write(out / "accuracy.txt") as handle:
        handle.write(table + "\n")
    from hexapod.pipeline.identify import model_metadata
    from hexapod.pipeline.results import write_trajectory

    ident = evaluation.identification
    extra = model_metadata(ident.settings if ident is not None else EstimatorSettings(), ident)
    poses = write_trajectory(out / "poses.csv", evaluation.trajectories["fused, causal"], command,
                             extra=extra)
    write_trajectory(out / "poses_smoothed.csv", evaluation.trajectories["fused, smoothed"], command,
                     extra=extra)
    png = plot_errors(out / "errors.png", rec.t, rec.reference, evaluation)
    print(f"wrote {poses}, {out / 'poses_smoothed.csv'}, {png}, {out / 'accuracy.txt'}")
    if not args.no_viewer:
        print(_viewer_page(hexapod, out, poses, rec_path))
    return 0
