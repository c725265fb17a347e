"""Text table and figure of identification results."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from estimation._infra.atomic import save_figure
from estimation.errors import DataError
from estimation.identification.result import StrutIdentification

__all__ = ["format_identification", "plot_identification"]


def _names(results: Sequence[StrutIdentification], names: Sequence[str] | None) -> list[str]:
    if names is None:
        return [f"strut{i + 1}" for i in range(len(results))]
    if len(names) != len(results):
        raise DataError(f"names: {len(names)} names; expected {len(results)}, one per result")
    return list(names)


def format_identification(results: Sequence[StrutIdentification],
                          names: Sequence[str] | None = None) -> str:
    """A short text table: mode, damping (with stds), scale factor, NIS before/after, status."""
    rows = ["strut     mode [Hz]        damping          scale factor     NIS before->after  "
            "status"]
    for name, r in zip(_names(results, names), results, strict=True):
        f, z, sf = (r.parameters[k] for k in ("mode_frequency_hz", "mode_damping", "scale_factor"))

        def cell(p, fmt):
            return (f"{p.value:{fmt}} +- {p.std:.2g}" if p.identified else "prior").ljust(16)

        status = "identified" if r.excited else "NOT identified"
        rows.append(f"{name:<9} {cell(f, '.4g')} {cell(z, '.3g')} {cell(sf, '.4f')} "
                    f"{r.nis_before:8.3g} -> {r.nis_after:<6.3g} {status}")
    rows += [f"{name}: {r.message}" for name, r in zip(_names(results, names), results, strict=True)]
    return "\n".join(rows)


def plot_identification(results: Sequence[StrutIdentification], path: str | Path, *,
                        names: Sequence[str] | None = None) -> Path:
    """Write a PNG: one row per strut, |H| and phase measured vs fitted, NIS before/after.

    Returns the path written. matplotlib is imported here (Agg backend), not
    at module import: it is slow to import and only the report needs it.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    n = max(len(results), 1)
    fig, axes = plt.subplots(n, 3, figsize=(12, 2.6 * n), squeeze=False)
    for row, (name, r) in enumerate(zip(_names(results, names), results, strict=True)):
        f = r.frf.freq_hz
        keep = f > 0
        ax_m, ax_p, ax_n = axes[row]
        ax_m.loglog(f[keep], np.abs(r.frf.measured[keep]), lw=0.8, label="measured")
        ax_m.loglog(f[keep], np.abs(r.frf.fitted[keep]), lw=1.2, label="fitted")
        ax_m.set_ylabel(f"{name}\n|H|")
        ax_p.semilogx(f[keep], np.degrees(np.angle(r.frf.measured[keep])), lw=0.8)
        ax_p.semilogx(f[keep], np.degrees(np.angle(r.frf.fitted[keep])), lw=1.2)
        ax_p.set_ylabel("phase [deg]")
        ax_n.bar(["before", "after"], [r.nis_before, r.nis_after], color=["0.6", "C1"])
        ax_n.axhline(1.0, color="k", lw=0.8, ls="--")
        ax_n.set_ylabel("mean accel NIS")
        ax_n.set_title("identified" if r.excited else "not identified", fontsize=9)
        if row == 0:
            ax_m.legend(fontsize=8)
        if row == n - 1:
            ax_m.set_xlabel("frequency [Hz]")
            ax_p.set_xlabel("frequency [Hz]")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        save_figure(fig, path, dpi=90)
    finally:
        plt.close(fig)
    return path
