"""Reproduce the paper's one-strut ladder on the digital twin, then pass it.

Model: a strut driven by a servo through a ball screw (lead error, backlash)
carries a structural mode between nut and strut end; the encoder sees the
motor side, the accelerometer (Kistler 8304B2 model) and the laser see the
strut end. Each run is a seeded 300 mm out-and-back minimum-jerk move with
rests, sampled at 1000 Hz. For every step of the paper's Table 2 (raw
accelerometer, FIR, velocity-corrected, paper KF, paper KF with pre-corrected
data, encoder alone), set up as the paper states (velocity zero at the rests
before and after the run; paper KF ``[x, v, a]`` with ``Q = 1.0² (m/s²)²`` per
step and ``R`` from the encoder's accuracy), with a second row where another
set-up is informative, and for the project's filter
(state ``[x_m, v_m, a_m, e, ė, d, ḋ, b_a]``, strut end ``p = x_m + e + d``)
and smoother, print the std of the position error against the laser beside
the paper's figure, then the NIS experiments for a large and a small ``Q``.

Run: ``python examples/reproduce_paper.py [--runs 20] [--out table.json]``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from hexapod.io import atomic_write
from hexapod.twin import StrutBedSpec
from hexapod.twin.ladder import PAPER_FIGURES_M, paper_figure, run_ladder


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description="Reproduce the paper's ladder on the twin.")
    parser.add_argument("--runs", type=int, default=20, help="number of seeded runs")
    parser.add_argument("--out", type=Path, default=None, help="also write the table as JSON")
    args = parser.parse_args(argv)

    ladder = run_ladder(StrutBedSpec(), range(args.runs))
    position = ladder.rms("position_std")
    print(f"std of position error vs laser, {args.runs} runs")
    print(f"{'step':<52}{'twin [mm]':>12}{'paper [mm]':>12}")
    for name, value in position.items():
        paper = paper_figure(name)
        paper_text = f"{paper * 1e3:12.4f}" if paper else f"{'-':>12}"
        print(f"{name:<52}{value * 1e3:12.4f}{paper_text}")
    velocity = ladder.rms("velocity_std")
    print("std of velocity error [mm/s]: "
          + ", ".join(f"{k} {v * 1e3:.3f}" for k, v in velocity.items()))
    print("NIS (1 dof) outside the 95 % bound: "
          + ", ".join(f"{k}: {v:.1%}" for k, v in ladder.nis_outside.items()))
    if args.out is not None:
        table = {"runs": args.runs, "position_std_m": position, "paper_m": PAPER_FIGURES_M,
                 "velocity_std_m_s": velocity, "nis_fraction_outside_95": ladder.nis_outside}
        with atomic_write(args.out) as handle:
            handle.write(json.dumps(table, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
