"""A budget study end to end, and its Markdown report with PNG figures and CSV tables.

:func:`run_study` computes everything for one machine and one
:class:`~hexapod.budget.spec.BudgetSpec`; :func:`write_report` writes
``report.md``, ``budget_*.png`` and ``budget_*.csv`` into a folder.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from hexapod.budget.dynamic import DynamicBudget, dynamic_budget, strut_noise_inputs
from hexapod.budget.figures import plot_contributions, plot_dynamic, plot_validation, plot_workspace
from hexapod.budget.iso import AxisTest, PoseTest, axis_test, pose_test
from hexapod.budget.iso_twin import SERIES, TwinIsoResult, TwinIsoSpec, twin_iso
from hexapod.budget.iso_twin import axis_rows as twin_axis_rows
from hexapod.budget.iso_twin import pose_rows as twin_pose_rows
from hexapod.budget.montecarlo import Validation, validate_linear
from hexapod.budget.spec import BudgetSpec
from hexapod.budget.static import StaticBudget, static_budget
from hexapod.budget.sweeps import SweepResult, design_grid, run_sweep
from hexapod.budget.workspace import GridSpec, WorkspaceBudget, workspace_budget
from hexapod.geometry import HexapodGeometry
from hexapod.io.safe_write import atomic_write
from hexapod.model import Hexapod

#: Platform rotations about z [deg] at home height probing the singularity of the symmetric layout.
SINGULARITY_PROBE_DEG = (60.0, 80.0, 85.0, 88.0, 89.0, 89.5)


@dataclass(frozen=True, eq=False)
class BudgetStudy:
    """Every result of one study (see :func:`run_study`)."""

    geometry: HexapodGeometry
    spec: BudgetSpec
    home: StaticBudget
    slice_map: WorkspaceBudget
    tilt_map: WorkspaceBudget
    full_grid: WorkspaceBudget
    validation: Validation
    singular: Validation
    dynamic: DynamicBudget
    axis: AxisTest
    poses: PoseTest
    sweep: SweepResult | None = None
    iso_twin: TwinIsoResult | None = None


def run_study(
    geometry: HexapodGeometry, spec: BudgetSpec | None = None, *, iso_twin: TwinIsoSpec | None = None
) -> BudgetStudy:
    """Static budget at home, slice maps, 6-D grid, MC validation, dynamic budget, ISO-style runs.

    With ``iso_twin`` the ISO tests are also run on the hexapod twin
    (:func:`hexapod.budget.iso_twin.twin_iso`, on all local cores; under a
    minute for the default :class:`TwinIsoSpec`).
    """
    spec = BudgetSpec() if spec is None else spec
    sources = spec.sources
    validation_poses = np.concatenate([
        geometry.home_pose[None],
        GridSpec.full(spec.validation_points).poses(geometry, spec.workspace).reshape(-1, 7),
    ])
    probe = np.array([np.r_[geometry.home_pose[:3], Rotation.from_euler("z", d, degrees=True).as_quat()]
                      for d in SINGULARITY_PROBE_DEG])
    return BudgetStudy(
        geometry=geometry,
        spec=spec,
        home=static_budget(geometry, sources),
        slice_map=workspace_budget(geometry, sources, spec.grid, spec.workspace),
        tilt_map=workspace_budget(geometry, sources, GridSpec(("rx", "ry"), spec.grid.points),
                                  spec.workspace),
        full_grid=workspace_budget(geometry, sources, GridSpec.full(spec.full_grid_points), spec.workspace),
        validation=validate_linear(geometry, sources, validation_poses,
                                   n_samples=spec.monte_carlo_samples, seed=spec.seed),
        singular=validate_linear(geometry, sources, probe, n_samples=max(spec.monte_carlo_samples // 4, 100),
                                 seed=spec.seed),
        dynamic=dynamic_budget(*strut_noise_inputs(spec.filter_spec, 1.0 / spec.sample_rate_hz,
                                                     spec.actual_noise)),
        axis=axis_test(geometry, sources, "x", seed=spec.seed, workspace=spec.workspace),
        poses=pose_test(geometry, sources, seed=spec.seed, workspace=spec.workspace),
        sweep=_sweep(spec),
        iso_twin=None if iso_twin is None else twin_iso(Hexapod.from_geometry(geometry), iso_twin,
                                                        workspace=spec.workspace),
    )


def _sweep(spec: BudgetSpec) -> SweepResult | None:
    # Designs are symmetric layouts: the default parameters overridden by the sweep's values.
    if not spec.sweep:
        return None
    designs = design_grid(spec.sweep, {"config": spec.sources})
    return run_sweep(designs, grid=GridSpec.full(spec.full_grid_points), workspace=spec.workspace,
                     rank_by=spec.sweep_rank_by, progress=False)


# ---------------------------------------------------------------------------- tables
def _write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    with atomic_write(path) as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def _markdown(rows: Sequence[dict[str, Any]], formats: dict[str, str]) -> str:
    keys = list(rows[0])
    lines = ["| " + " | ".join(keys) + " |", "|" + "|".join("---" for _ in keys) + "|"]
    for row in rows:
        cells = [format(row[k], formats.get(k, "")) if isinstance(row[k], float) else str(row[k])
                 for k in keys]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def home_rows(budget: StaticBudget) -> list[dict[str, Any]]:
    """Contribution table at home in µm / µrad and % of variance."""
    rows = budget.table()
    for row in rows:
        row["position_share_pct"] = 100 * row.pop("position_share")
        row["orientation_share_pct"] = 100 * row.pop("orientation_share")
    return rows


def validation_rows(validation: Validation) -> list[dict[str, Any]]:
    """One row per pose: linear and MC std of x and rz, worst relative difference, δ, agreement."""
    rows = []
    for k in range(len(validation.poses)):
        rel = validation.relative_difference[k]
        rows.append({
            "pose": k,
            "lin_x_um": 1e6 * validation.linear_std[k, 0], "mc_x_um": 1e6 * validation.mc_std[k, 0],
            "lin_rz_urad": 1e6 * validation.linear_std[k, 5], "mc_rz_urad": 1e6 * validation.mc_std[k, 5],
            "worst_rel_diff_pct": 100 * float(np.max(np.abs(rel))),
            "delta_x_um": 1e6 * validation.delta[k, 0],
            "condition": float(validation.condition[k]),
            "unsolved": int(validation.failed[k]),
            "agree": bool(validation.agree[k]),
        })
    return rows


# ---------------------------------------------------------------------------- report
_UM = {k: ".2f" for k in ("x_um", "y_um", "z_um", "rx_urad", "ry_urad", "rz_urad", "position_um",
                          "orientation_urad", "lin_x_um", "mc_x_um", "lin_rz_urad", "mc_rz_urad")}
_FORMATS = {**_UM, "position_share_pct": ".1f", "orientation_share_pct": ".1f", "worst_rel_diff_pct": ".2f",
            "delta_x_um": ".2g", "condition": ".3g", "std_um": ".3f", "value_um": ".2f"}


def _dominant_counts(result: WorkspaceBudget) -> str:
    names, counts = np.unique(result.dominant[result.reachable], return_counts=True)
    order = np.argsort(-counts)
    return ", ".join(f"{result.budget.names[int(names[i])]} at {counts[i]} poses" for i in order)


def _sources_section(study: BudgetStudy) -> str:
    rows = [{"source": s.name, "behaviour": s.behaviour, "correlation": s.correlation,
             "distribution": s.distribution,
             "value": ", ".join(f"{f}={getattr(s, f):.3g}" for f in s.UNITS)} for s in study.spec.sources]
    return _markdown(rows, {})


def _twin_iso_section(result: TwinIsoResult | None, out: Path) -> str:
    """The ISO figures of the twin runs (and their CSVs), or nothing when they were not run."""
    if result is None:
        return ""
    spec = result.spec
    axis, poses = twin_axis_rows(result), twin_pose_rows(result)
    _write_csv(out / "budget_iso230_twin.csv", axis)
    _write_csv(out / "budget_iso9283_twin.csv", poses)
    worst = [{"series": name, **{f"max_{k}": max(r[k] for r in poses if r["series"] == name)
                                 for k in poses[0] if k not in ("series", "pose")}} for name in SERIES]
    return f"""
## ISO 230-2 and ISO 9283 style tests on the hexapod twin

Simulated runs of the digital twin (servo, lead error, backlash, structural modes,
thermal growth, sensor noise), {result.simulated_s:.0f} s of motion in all, first seed {spec.seed}; at
each stop the mean over the last {1e3 * spec.window_s:g} ms of a {1e3 * spec.dwell_s:g} ms dwell. Series:
`machine` = truth − command (the machine's positioning), `encoder` = encoder-only FK pose −
truth, `fused` = fused pose ({"smoothed" if spec.smooth else "causal"}) − truth; truth is what a laser
tracker would see.

ISO 230-2 along {spec.axis}: {spec.n_targets} targets over ±{1e3 * spec.travel_m:g} mm, {spec.n_runs}
bidirectional runs (one simulation and noise seed each), {1e3 * spec.overrun_m:g} mm overrun at the
reversals [µm]:

{_markdown(axis, {k: ".2f" for k in axis[0] if k != "figure"})}

ISO 9283: P1 (home) and P2–P5 at 80 % of the diagonals of a ±{1e3 * spec.pose_half_size_m:g} mm cube,
{spec.n_cycles} cycles in one simulation; worst pose per series (all poses in `budget_iso9283_twin.csv`):

{_markdown(worst, {k: ".2f" for k in worst[0] if k != "series"})}
"""


def write_report(study: BudgetStudy, out_dir: Path | str, figures_dir: Path | str | None = None) -> Path:
    """Write ``report.md`` and ``budget_*.csv`` to ``out_dir``, ``budget_*.png`` to ``figures_dir``.

    ``figures_dir`` defaults to ``out_dir``; the report links the figures by
    relative path. Returns the report path.
    """
    out = Path(out_dir)
    figs = out if figures_dir is None else Path(figures_dir)
    out.mkdir(parents=True, exist_ok=True)
    figs.mkdir(parents=True, exist_ok=True)
    link = Path(os.path.relpath(figs, out)).as_posix()
    g, spec = study.geometry, study.spec
    home = home_rows(study.home)
    _write_csv(out / "budget_home.csv", home)
    plot_contributions(study.home, figs / "budget_contributions.png")
    slice_ = study.slice_map
    map_rows = []
    for index in np.ndindex(slice_.position_std.shape):
        row = {a: float(v[i]) for a, v, i in zip(slice_.grid.axes, slice_.axis_values, index, strict=True)}
        row.update(position_um=1e6 * float(slice_.position_std[index]),
                   orientation_urad=1e6 * float(slice_.orientation_std[index]),
                   dominant=(slice_.budget.names[int(slice_.dominant[index])]
                             if slice_.reachable[index] else ""),
                   condition=float(slice_.condition[index]), reachable=bool(slice_.reachable[index]))
        map_rows.append(row)
    _write_csv(out / "budget_workspace.csv", map_rows)
    if len(slice_.grid.axes) == 2:
        plot_workspace(slice_, figs / "budget_workspace.png")
    plot_workspace(study.tilt_map, figs / "budget_workspace_tilt.png")
    validation = validation_rows(study.validation)
    singular = validation_rows(study.singular)
    for row, deg in zip(singular, SINGULARITY_PROBE_DEG, strict=True):
        row["pose"] = f"rz={deg:g}°"
    _write_csv(out / "budget_validation.csv", validation + singular)
    plot_validation(study.validation, study.singular, figs / "budget_validation.png")
    dyn_rows = [{"input": n, "std_um": 1e6 * float(s)} for n, s in zip(study.dynamic.names, study.dynamic.std,
                                                                      strict=True)]
    dyn_rows.append({"input": "total", "std_um": 1e6 * study.dynamic.total_std})
    _write_csv(out / "budget_dynamic.csv", dyn_rows)
    plot_dynamic(study.dynamic, figs / "budget_dynamic.png")
    axis = study.axis
    iso230 = [{"figure": name, "value_um": 1e6 * value} for name, value in (
        ("accuracy A", axis.accuracy), ("repeatability R", axis.repeatability),
        ("reversal B", axis.reversal), ("systematic deviation E", axis.systematic))]
    _write_csv(out / "budget_iso230.csv", iso230)
    pt = study.poses
    iso9283 = [{"pose": f"P{k + 1}", "AP_um": 1e6 * float(pt.position_accuracy[k]),
                "RP_um": 1e6 * float(pt.position_repeatability[k]),
                **{f"AP_{a}_urad": 1e6 * float(pt.orientation_accuracy[k, j]) for j, a in enumerate("abc")},
                **{f"RP_{a}_urad": 1e6 * float(pt.orientation_repeatability[k, j])
                   for j, a in enumerate("abc")}}
               for k in range(len(pt.poses))]
    _write_csv(out / "budget_iso9283.csv", iso9283)
    full = study.full_grid
    v = study.validation
    worst_rel = float(np.max(np.abs(v.relative_difference)))
    delta_um = 1e6 * float(np.max(v.delta[:, :3]))
    text = f"""# Accuracy budget

Machine: base radius {np.linalg.norm(g.base_anchors[0, :2]):.3f} m, platform radius
{np.linalg.norm(g.platform_anchors[0, :2]):.3f} m, home height {g.home_pose[2]:.3f} m, stroke
[{g.length_min:.3f}, {g.length_max:.3f}] m, TCP offset {np.round(g.tcp_offset[:3], 4).tolist()} m.
Workspace ±{1e3 * spec.workspace.translation_m:g} mm, ±{np.degrees(spec.workspace.rotation_rad):g}°.
Sensors per strut: accelerometer noise {1e6 * spec.accelerometer.noise_density_g_per_sqrt_hz:.2f} µg/√Hz,
vibration {1e3 * spec.accelerometer.vibration_noise_g:g} mg rms; encoder resolution
{1e6 * spec.encoder.resolution_m:g} µm; strut filter at {spec.sample_rate_hz:g} Hz.

Standard uncertainties (k = 1) of the TCP pose on its local tangent ``[v, w]``,
first-order (GUM) propagation; position and orientation are RMS radial values
(root of the trace of the 3x3 block). Seed {spec.seed}.

## Error sources

{_sources_section(study)}

## Contributions at home

![contributions]({link}/budget_contributions.png)

{_markdown(home, _FORMATS)}

## Workspace

![workspace]({link}/budget_workspace.png)

Slice {"-".join(slice_.grid.axes)} ({slice_.grid.points} points per axis): position std
{1e6 * np.nanmin(slice_.position_std):.2f} – {1e6 * slice_.worst_position_std:.2f} µm, orientation std up to
{1e6 * slice_.worst_orientation_std:.2f} µrad, condition number up to {np.max(slice_.condition):.3g}.

Full 6-D grid ({full.grid.points}^6 = {full.position_std.size} poses, {100 * full.reachable.mean():.1f} %
reachable): worst position std {1e6 * full.worst_position_std:.2f} µm, workspace RMS
{1e6 * full.rms_position_std:.2f} µm, worst orientation std {1e6 * full.worst_orientation_std:.2f} µrad,
condition number up to {np.max(full.condition):.3g}. Dominant position source over
the grid: {_dominant_counts(full)}.

![tilt slice]({link}/budget_workspace_tilt.png)

## Linear vs Monte Carlo

Nonlinear Monte Carlo (perturbed machines solved by Newton forward kinematics,
each source drawn from its own distribution), {v.n_samples} samples per pose at
home and the {spec.validation_points}^6 corners of the workspace. Numerical tolerance δ
(JCGM 101, two significant digits) up to {delta_um:.2g} µm; agreement criterion
|s_MC − s_lin| ≤ max(δ, {100 * v.rel_tol:g} % s_lin) on all six components.
**{int(v.agree.sum())} of {len(v.agree)} poses agree; worst difference {100 * worst_rel:.2f} %.**

Towards the singularity (platform turned about z at home height, outside the workspace):

{_markdown(singular, _FORMATS)}

{chr(10).join("- " + line for line in study.singular.disagreements()) or "- none"}

![validation]({link}/budget_validation.png)

## Dynamic budget of one strut's fusion filter

![dynamic]({link}/budget_dynamic.png)

{_markdown(dyn_rows, _FORMATS)}

## ISO 230-2 style test along x (simulated, {axis.n_runs} bidirectional runs, {len(axis.targets_m)} targets)

{_markdown(iso230, _FORMATS)}

## ISO 9283 style pose test (simulated, {pt.n_cycles} cycles, P1 centre, P2–P5 at 80 % of the cube diagonal)

{_markdown(iso9283, {k: ".2f" for k in iso9283[0] if k != "pose"})}

The runs are simulated on the budget's linear error model: systematic sources
are drawn once (one machine), random ones at each visit, backlash takes the side
of each strut's approach.
{_twin_iso_section(study.iso_twin, out)}"""
    if study.sweep is not None:
        sweep_rows = [{"rank": k + 1, "design": r.name,
                       "worst_um": 1e6 * r.worst_position_std, "rms_um": 1e6 * r.rms_position_std,
                       "worst_urad": 1e6 * r.worst_orientation_std, "max_condition": r.max_condition,
                       "reachable_pct": 100 * r.reachable_fraction, "dominant": r.dominant_source,
                       "error": r.error or ""} for k, r in enumerate(study.sweep.ranked)]
        _write_csv(out / "budget_sweep.csv", sweep_rows)
        text += f"""
## Design sweep (ranked by {study.sweep.rank_by} position std over the {full.grid.points}^6 grid)

{_markdown(sweep_rows, {k: ".2f" for k in ("worst_um", "rms_um", "worst_urad", "max_condition",
                                            "reachable_pct")})}
"""
    path = out / "report.md"
    with atomic_write(path) as handle:
        handle.write(text)
    return path
