"""Figures of a budget study: contributions, workspace maps, dynamic PSD, MC validation (PNG).

Built on ``matplotlib.figure.Figure`` rather than ``pyplot``, so writing a
report never touches the global backend or figure state.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure

from estimation.errors import ConfigError
from hexapod.budget.dynamic import DynamicBudget
from hexapod.budget.montecarlo import Validation
from hexapod.budget.static import StaticBudget
from hexapod.budget.workspace import WorkspaceBudget
from hexapod.io.safe_write import save_figure


def plot_contributions(budget: StaticBudget, path: Path) -> None:
    """Horizontal bars of each source's position [µm] and orientation [µrad] std at one pose."""
    fig = Figure(figsize=(10, 0.45 * len(budget.names) + 1.5))
    axes = fig.subplots(1, 2, sharey=True)
    y = np.arange(len(budget.names))
    axes[0].barh(y, 1e6 * budget.position_std, color="tab:blue")
    axes[1].barh(y, 1e6 * budget.orientation_std, color="tab:orange")
    axes[0].set_yticks(y, budget.names)
    axes[0].invert_yaxis()
    axes[0].set_xlabel("TCP position std (RMS radial) [µm]")
    axes[1].set_xlabel("TCP orientation std (RMS) [µrad]")
    for ax in axes:
        ax.grid(axis="x", alpha=0.3)
    fig.suptitle(f"Contributions at home; combined {1e6 * budget.combined_position_std:.1f} µm, "
                 f"{1e6 * budget.combined_orientation_std:.1f} µrad")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)


def _axis_label(axis: str) -> tuple[float, str]:
    return (1e3, f"{axis} [mm]") if axis in ("x", "y", "z") else (np.degrees(1.0), f"{axis} [deg]")


def plot_workspace(result: WorkspaceBudget, path: Path) -> None:
    """2x2 maps over a 2-D slice: position std, orientation std, dominant source, condition number."""
    if len(result.grid.axes) != 2:
        raise ConfigError(f"grid.axes: {list(result.grid.axes)}; a map needs a 2-D slice (two axes)")
    (sx, lx), (sy, ly) = (_axis_label(a) for a in result.grid.axes)
    X, Y = np.meshgrid(sx * result.axis_values[0], sy * result.axis_values[1], indexing="ij")
    fig = Figure(figsize=(10, 8.5))
    axes = fig.subplots(2, 2)
    panels = [
        (1e6 * result.position_std, "combined position std [µm]", "viridis"),
        (1e6 * result.orientation_std, "combined orientation std [µrad]", "magma"),
        (None, "dominant source (position)", None),
        (result.condition, "IK Jacobian condition number", "cividis"),
    ]
    for ax, (data, title, cmap) in zip(axes.flat, panels, strict=True):
        if data is None:
            names = result.budget.names
            used = np.unique(result.dominant[result.dominant >= 0])
            colours = colormaps["tab10"]
            index = np.searchsorted(used, np.where(result.dominant >= 0, result.dominant, used[0]))
            mesh = ax.pcolormesh(X, Y, index, cmap=ListedColormap(
                [colours(int(u) % 10) for u in used]), vmin=-0.5, vmax=len(used) - 0.5, shading="auto")
            bar = fig.colorbar(mesh, ax=ax, ticks=range(len(used)))
            bar.ax.set_yticklabels([names[int(u)] for u in used])
        else:
            mesh = ax.pcolormesh(X, Y, data, cmap=cmap, shading="auto")
            fig.colorbar(mesh, ax=ax)
        ax.set_title(title)
        ax.set_xlabel(lx)
        ax.set_ylabel(ly)
        ax.set_aspect("auto")
    fixed = ", ".join(f"{k}={v:g}" for k, v in result.grid.fixed.items()) or "other axes at home"
    fig.suptitle(f"Workspace slice {result.grid.axes[0]}-{result.grid.axes[1]} ({fixed})")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)


def plot_dynamic(budget: DynamicBudget, path: Path) -> None:
    """Position-error PSD per input and cumulative RMS (one strut's fusion filter)."""
    f = budget.frequencies_hz
    keep = f > 0
    fig = Figure(figsize=(9, 8))
    top, bottom = fig.subplots(2, 1, sharex=True)
    for name, psd, cum in zip(budget.names, budget.psd, budget.cumulative_rms, strict=True):
        top.loglog(f[keep], psd[keep], label=name)
        bottom.semilogx(f[keep], 1e6 * cum[keep], label=name)
    bottom.semilogx(f[keep], 1e6 * budget.total_cumulative_rms[keep], "k", lw=2, label="total")
    top.set_ylabel("position-error PSD [m²/Hz]")
    bottom.set_ylabel("cumulative RMS [µm]")
    bottom.set_xlabel("frequency [Hz]")
    top.legend(fontsize=8)
    bottom.legend(fontsize=8)
    for ax in (top, bottom):
        ax.grid(which="both", alpha=0.3)
    bottom.set_xlim(1e-3, f[-1])  # below 1 mHz nothing happens at these rates
    fig.suptitle(f"Strut fusion filter: total {1e6 * budget.total_std:.2f} µm")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)


def plot_validation(validation: Validation, singular: Validation, path: Path) -> None:
    """Worst relative std difference (MC vs linear) against the IK condition number."""
    fig = Figure(figsize=(7, 4.5))
    ax = fig.subplots()
    for v, label, marker in ((validation, "workspace grid", "o"), (singular, "towards rz = 90°", "s")):
        rel = 100 * np.max(np.abs(v.relative_difference), axis=1)
        rel = np.maximum(np.where(np.isfinite(rel), rel, 1e3), 1e-3)
        ax.loglog(v.condition, rel, marker, label=label)
        bad = v.failed > 0
        if np.any(bad):
            ax.loglog(v.condition[bad], rel[bad], "rx", ms=12, label=f"{label}: samples unsolved")
    ax.axhline(100 * validation.rel_tol, color="r", ls="--", label=f"{100 * validation.rel_tol:g} %")
    ax.set_xlabel("IK Jacobian condition number")
    ax.set_ylabel("worst |s_MC - s_lin| / s_lin [%]")
    ax.legend()
    ax.grid(which="both", alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)


def plot_before_after(before: StaticBudget, after: StaticBudget, path: Path, *,
                      labels: tuple[str, str] = ("before calibration", "after calibration")) -> None:
    """Paired bars of each source's TCP position std [µm] in two budgets (e.g. before/after calibration)."""
    names = list(dict.fromkeys([*before.names, *after.names]))

    def values(budget: StaticBudget) -> np.ndarray:
        std = dict(zip(budget.names, 1e6 * budget.position_std, strict=True))
        return np.array([std.get(n, 0.0) for n in names])

    fig = Figure(figsize=(8, 0.45 * len(names) + 1.5))
    ax = fig.subplots()
    y = np.arange(len(names))
    for offset, budget, label, colour in ((-0.2, before, labels[0], "tab:grey"),
                                          (0.2, after, labels[1], "tab:blue")):
        ax.barh(y + offset, values(budget), height=0.4, color=colour,
                label=f"{label}: {1e6 * budget.combined_position_std:.1f} µm combined")
    ax.set_yticks(y, names)
    ax.invert_yaxis()
    ax.set_xlabel("TCP position std at home (RMS radial) [µm]")
    ax.grid(axis="x", alpha=0.3)
    ax.legend(loc="lower right")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
