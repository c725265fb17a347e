"""Identification of one strut's model from its own recording, on struts far from any default.

``python -m benchmarks.bench_identify [--seeds 20]`` writes
``benchmarks/results/identify.json`` and ``identify.md``. Each seed draws a
strut (mode log-uniform in 20-150 Hz, damping log-uniform in 0.01-0.08),
simulates one 300 mm out-and-back run on the single-strut bed twin,
identifies the model from the encoder and accelerometer alone
(:func:`estimation.identification.identify_strut`), and scores the fused
position error (std vs the laser, both from the first sample, as in
``bench_strut``) relative to the encoder's with

(a) the identified model, (b) the true model (mode and damping set to the
truth, other fields as identified), (c) the old fixed default
``StrutModelSpec()``, (d) the conservative model ``conservative_spec``.

Goal: (a) within 10 % of (b) on every seed and never above 1.0x the encoder.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace

import numpy as np
from threadpoolctl import threadpool_limits

from benchmarks._results import write_results
from benchmarks._six_struts import divergence_case, six_struts
from benchmarks._six_struts import markdown as six_markdown
from benchmarks._six_struts import timing_10s as six_timing_10s
from estimation.filters.models import StrutModelSpec
from estimation.filters.strut_filter import fuse_strut
from estimation.identification import conservative_spec, identify_strut
from hexapod.config import load_config
from hexapod.twin.strut_bed import MoveSpec, StrutBedSpec, simulate_strut_bed

#: Ranges the test struts are drawn from (log-uniform), far from the 27 Hz default.
MODE_RANGE_HZ = (20.0, 150.0)
DAMPING_RANGE = (0.01, 0.08)


def draw_strut(seed: int) -> tuple[float, float]:
    """Mode frequency [Hz] and damping [-] of seed ``seed``'s strut."""
    rng = np.random.default_rng(seed)
    f = float(np.exp(rng.uniform(*np.log(MODE_RANGE_HZ))))
    z = float(np.exp(rng.uniform(*np.log(DAMPING_RANGE))))
    return f, z


def _sensor(bed: StrutBedSpec) -> dict[str, object]:
    """What the bed's model file tells: the accelerometer's own response (its data sheet)
    and the screw's nut process (the shipped ``[strut_bed]``), known, not fitted."""
    return {"accel_bandwidth_hz": bed.accelerometer.bandwidth_hz,
            "accel_bandwidth_order": min(bed.accelerometer.bandwidth_order, 4),
            "known": load_config().strut_bed.model}


def _error(position: np.ndarray, laser: np.ndarray) -> float:
    return float(np.std((position - position[0]) - laser))


def single_strut(seeds: range | list[int]) -> dict:
    """Identify and score one strut per seed; returns per-seed rows and summary figures."""
    rows = []
    for seed in seeds:
        f, z = draw_strut(seed)
        bed = StrutBedSpec(mode_frequency_hz=f, mode_damping=z)
        run = simulate_strut_bed(bed, seed)
        start = time.perf_counter()
        ident = identify_strut(run.t, run.encoder, run.accel, **_sensor(bed))
        seconds = time.perf_counter() - start
        enc = _error(run.encoder, run.laser)
        specs = {"identified": ident.spec,
                 "true_mode": replace(ident.spec, mode_frequency_hz=f, mode_damping=z),
                 "default": StrutModelSpec(),
                 "conservative": conservative_spec(r_encoder=ident.spec.r_encoder,
                                                   r_accel=ident.parameters["r_accel"].value)}
        ratios = {}
        for name, spec in specs.items():
            fused = fuse_strut(run.t, run.encoder, run.accel, spec=spec,
                               accelerometer=bed.accelerometer)
            ratios[name] = _error(fused.position, run.laser) / enc
        p = ident.parameters
        rows.append({
            "seed": seed, "true_frequency_hz": f, "true_damping": z, "excited": ident.excited,
            "frequency_hz": p["mode_frequency_hz"].value, "frequency_std_hz": p["mode_frequency_hz"].std,
            "damping": p["mode_damping"].value, "damping_std": p["mode_damping"].std,
            "scale_factor": p["scale_factor"].value, "nis_before": ident.nis_before,
            "nis_after": ident.nis_after, "seconds": seconds, "encoder_error_m": enc,
            "ratio": ratios, "message": ident.message})
    ident_rows = [r for r in rows if r["excited"]]
    f_err = np.array([abs(r["frequency_hz"] / r["true_frequency_hz"] - 1) for r in ident_rows])
    z_err = np.array([abs(r["damping"] / r["true_damping"] - 1) for r in ident_rows])
    a = np.array([r["ratio"]["identified"] for r in rows])
    b = np.array([r["ratio"]["true_mode"] for r in rows])

    def stat(x: np.ndarray) -> dict[str, float]:
        return {"median": float(np.median(x)), "worst": float(np.max(x))} if x.size else {}

    summary = {
        "seeds": len(rows), "identified": len(ident_rows),
        "frequency_rel_error": stat(f_err), "damping_rel_error": stat(z_err),
        "ratio_identified": stat(a), "ratio_true_mode": stat(b),
        "ratio_default": stat(np.array([r["ratio"]["default"] for r in rows])),
        "ratio_conservative": stat(np.array([r["ratio"]["conservative"] for r in rows])),
        "within_10pct_of_true": int(np.sum(a <= 1.1 * b)),
        "not_above_encoder": int(np.sum(a <= 1.0)),
        "seconds_per_strut_median": float(np.median([r["seconds"] for r in rows])),
    }
    return {"summary": summary, "rows": rows}


def timing_10s(seeds: range | list[int]) -> dict[str, float]:
    """Identification time [s] of 10 s, 1 kHz recordings (2 s moves), one strut per seed."""
    move = MoveSpec(move_duration_s=2.0, rest_between_s=2.0, rest_after_s=3.0)
    times = []
    for seed in seeds:
        f, z = draw_strut(seed)
        run = simulate_strut_bed(StrutBedSpec(mode_frequency_hz=f, mode_damping=z, move=move), seed)
        start = time.perf_counter()
        identify_strut(run.t, run.encoder, run.accel, **_sensor(StrutBedSpec()))
        times.append(time.perf_counter() - start)
    return {"struts": len(times), "median_s": float(np.median(times)), "max_s": float(np.max(times)),
            "six_struts_s": 6 * float(np.median(times))}


def _markdown(single: dict, timing: dict[str, float]) -> str:
    s = single["summary"]
    lines = [f"# Identification of one strut ({s['seeds']} seeded struts, mode 20-150 Hz, "
             "damping 0.01-0.08, log-uniform)", "",
             f"Identified: {s['identified']} of {s['seeds']}; the others run the conservative "
             "model. Frequency error |f/f_true - 1|: median "
             f"{s['frequency_rel_error'].get('median', float('nan')):.2%}, worst "
             f"{s['frequency_rel_error'].get('worst', float('nan')):.2%}; damping error: median "
             f"{s['damping_rel_error'].get('median', float('nan')):.0%}, worst "
             f"{s['damping_rel_error'].get('worst', float('nan')):.0%}.", "",
             "Fused / encoder position-error ratio (std vs laser):", "",
             "| model | median | worst |", "|---|---|---|"]
    for key, label in (("ratio_identified", "(a) identified"),
                       ("ratio_true_mode", "(b) true mode, rest as identified"),
                       ("ratio_default", "(c) fixed default StrutModelSpec()"),
                       ("ratio_conservative", "(d) conservative_spec")):
        lines.append(f"| {label} | {s[key]['median']:.3f} | {s[key]['worst']:.3f} |")
    lines += ["", f"(a) within 10 % of (b): {s['within_10pct_of_true']} of {s['seeds']} seeds; "
              f"(a) <= 1.0x encoder: {s['not_above_encoder']} of {s['seeds']}.",
              f"Identification time per strut (median, 4.5 s at 1 kHz): "
              f"{s['seconds_per_strut_median']:.2f} s; 10 s at 1 kHz: median "
              f"{timing['median_s']:.2f} s, worst {timing['max_s']:.2f} s over {timing['struts']} "
              f"struts, so six struts take about {timing['six_struts_s']:.1f} s in series. "
              "Measured on a shared 2-core machine with OPENBLAS_NUM_THREADS=1 (a threaded BLAS "
              "spends more time waking threads than solving 8x8 problems).", "",
              "| seed | f true [Hz] | f id [Hz] | zeta true | zeta id | (a) | (b) | (c) | (d) | "
              "NIS before -> after | s |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in single["rows"]:
        q = r["ratio"]
        fid = f"{r['frequency_hz']:.2f}" if r["excited"] else "not id."
        zid = f"{r['damping']:.4f}" if r["excited"] else "-"
        lines.append(f"| {r['seed']} | {r['true_frequency_hz']:.2f} | {fid} | "
                     f"{r['true_damping']:.4f} | {zid} | {q['identified']:.3f} | "
                     f"{q['true_mode']:.3f} | {q['default']:.3f} | {q['conservative']:.3f} | "
                     f"{r['nis_before']:.3g} -> {r['nis_after']:.3g} | {r['seconds']:.2f} |")
    lines += ["", "Not identified:", ""]
    lines += [f"- seed {r['seed']}: {r['message']}" for r in single["rows"] if not r["excited"]]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--six-seeds", type=int, default=5, help="randomised six-strut twins")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    # Thousands of 10x10 products per likelihood: a threaded BLAS only wakes threads.
    with threadpool_limits(limits=1, user_api="blas"):
        single = single_strut(range(args.seeds))
        timing = timing_10s(range(100, 105))
    six = six_struts(list(range(1, args.six_seeds + 1)))
    divergence = divergence_case(2)
    machine_timing = six_timing_10s()
    markdown = _markdown(single, timing) + "\n\n" + six_markdown(six, divergence, machine_timing)
    path = write_results("identify", {"single_strut": single, "timing_10s": timing,
                                      "six_struts": six, "divergence": divergence,
                                      "six_timing_10s": machine_timing}, markdown)
    print(markdown)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
