"""``hexapod budget [--config FILE] --out DIR``: the accuracy-budget report of a machine and its sensors.

The file is the project configuration (:func:`hexapod.config.load_config`:
``[geometry]``, ``[sensors.*]``, ``[estimator]``, ``[twin]``, defaults from the
shipped ``default.toml``) plus an optional ``[budget]`` table
(:meth:`hexapod.budget.BudgetSpec.from_dict`). Without a file: the default
machine and the paper's sensors.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from hexapod.cli import _files

if TYPE_CHECKING:
    from hexapod.budget.spec import BudgetSpec
    from hexapod.geometry import HexapodGeometry


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hexapod budget``."""
    parser = subparsers.add_parser("budget", help="write an accuracy-budget report (Markdown, PNG, CSV)")
    parser.add_argument("--config", type=Path, default=None,
                        help="TOML file ([geometry], [budget], [sensors.*])")
    parser.add_argument("--out", type=Path, required=True, help="folder for report.md, figures and CSVs")
    parser.add_argument("--figures", type=Path, default=None,
                        help="folder for the PNG figures (default: --out)")
    parser.add_argument("--iso-twin", action="store_true",
                        help="add ISO 230-2 / ISO 9283 figures from simulated runs of the hexapod twin "
                        "(encoder-only and fused vs truth; about a minute)")
    parser.set_defaults(func=run)


def load_budget_config(path: Path | None) -> tuple[HexapodGeometry, BudgetSpec]:
    """Geometry and budget spec from a TOML file (``None``: the shipped defaults)."""
    from hexapod.budget.spec import BudgetSpec
    from hexapod.config import load_config

    config = load_config(path)
    return config.geometry, BudgetSpec.from_dict(config.budget, config=config)


def run(args: argparse.Namespace) -> int:
    """Run the study and write the report; print where it went and the headline numbers."""
    _files.check_output_folder(args.out, inputs=(args.config,))
    if args.figures is not None:
        _files.check_output_folder(args.figures, inputs=(args.config,), option="--figures")
    from hexapod.budget.report import run_study, write_report

    geometry, spec = load_budget_config(args.config)
    if args.iso_twin:
        from hexapod.budget.iso_twin import TwinIsoSpec

        study = run_study(geometry, spec, iso_twin=TwinIsoSpec())
    else:
        study = run_study(geometry, spec)
    path = write_report(study, args.out, args.figures)
    home = study.home
    print(f"TCP std at home: {1e6 * home.combined_position_std:.2f} µm, "
          f"{1e6 * home.combined_orientation_std:.2f} µrad; workspace worst "
          f"{1e6 * study.full_grid.worst_position_std:.2f} µm; "
          f"MC agreement {int(study.validation.agree.sum())}/{len(study.validation.agree)} poses")
    print(f"report: {path}")
    return 0
