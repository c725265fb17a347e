"""Randomised twins over the widened ranges: never worse than the encoder, close to told?

50 single-strut beds through ``hexapod strut``'s functions and 50 six-strut
machines through ``hexapod estimate``'s, no model file (identification on the
recording), causal, drawn from :meth:`hexapod.twin.randomised.StrutRanges.widened`
(modes 12–200 Hz, damping 0.5–10 %, servo and accelerometer dynamics, floor
vibration, 500 Hz–5 kHz) with slow, gentle, fast and reversing moves
(:mod:`hexapod.twin.randomised_motion`, the kind cycling with the seed).
Each is compared with the encoder alone and with the project's filter told
the true mode and damping. Then the fast-strut machine
(:mod:`benchmarks._fast_struts`). Goals: worse than the encoder on 0,
within 10 % of told on ≥ 90 %; every miss listed with its cause.

``python -m benchmarks.bench_widened_twins [--quick N]`` →
``benchmarks/results/widened_twins.{json,md}``; progress on stderr.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
from threadpoolctl import threadpool_limits

from benchmarks._fast_struts import FAST_RANGES, PATH_NAMES, fast_struts
from benchmarks._results import RESULTS, write_results
from benchmarks._widened import SIGMAS, WIDE, single_strut, six_struts
from hexapod import Hexapod
from hexapod.config import load_config
from hexapod.pipeline.settings import EstimatorSettings
from kinematics.forward import ForwardSolver

FAST_SEEDS = [1, 2, 3]


def _note(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def _counts(ratio: list[float | None], told: list[float | None]) -> dict:
    """Goal counts; a run with no result (the command would exit with an error) is within
    nothing and counted apart."""
    r = np.array([np.nan if v is None else v for v in ratio])
    b = np.array([np.nan if v is None else v for v in told])
    ok = np.isfinite(r)
    return {"n": int(r.size), "no_result": int(np.sum(~ok)),
            "worse_than_encoder": int(np.sum(r[ok] > 1.0)),
            "within_10pct_of_told": int(np.sum(r[ok] <= 1.1 * b[ok])),
            "median_ratio": float(np.median(r[ok])), "worst_ratio": float(np.max(r[ok])),
            "median_told_ratio": float(np.nanmedian(b))}


def _f(value: float | None) -> str:
    return "no result" if value is None else f"{value:.3f}"


def _summary(single: list[dict], six: list[dict]) -> dict:
    return {"single_strut": _counts([r["ratio"] for r in single], [r["told_ratio"] for r in single]),
            "six_position": _counts([r["position_ratio"] for r in six],
                                    [r["told_position_ratio"] for r in six]),
            "six_orientation": _counts([r["orientation_ratio"] for r in six],
                                       [r["told_orientation_ratio"] for r in six])}


def _range_text() -> str:
    w = WIDE
    return (f"modes {w.mode_frequency_hz[0]:.0f}-{w.mode_frequency_hz[1]:.0f} Hz, damping "
            f"{w.mode_damping[0]:.3f}-{w.mode_damping[1]:.2f} (log-uniform); servo "
            f"{w.servo_bandwidth_hz[0]:.0f}-{w.servo_bandwidth_hz[1]:.0f} Hz, damping "
            f"{w.servo_damping[0]}-{w.servo_damping[1]}; accelerometer bandwidth "
            f"{w.accel_bandwidth_hz[0]:.0f}-{w.accel_bandwidth_hz[1]:.0f} Hz (at most 0.45 fs), "
            f"order {'/'.join(map(str, w.accel_bandwidth_orders))}, environmental noise "
            f"{1e3 * w.vibration_noise_g[0]:.1f}-{1e3 * w.vibration_noise_g[1]:.0f} mg; floor "
            f"{1e6 * w.floor_velocity_m_s[0]:.0f}-{1e6 * w.floor_velocity_m_s[1]:.0f} µm/s rms at "
            f"{w.floor_vibration_hz[0]:.0f}-{w.floor_vibration_hz[1]:.0f} Hz; DAQ "
            f"{w.sample_rate_hz[0]:.0f}-{w.sample_rate_hz[1]:.0f} Hz")


def _goal_line(name: str, c: dict) -> str:
    share = c["within_10pct_of_told"] / c["n"]
    return (f"| {name} | {c['n']} | {c['worse_than_encoder']} | {c['no_result']} | "
            f"{c['within_10pct_of_told']} ({share:.0%}) | {c['median_ratio']:.3f} | "
            f"{c['worst_ratio']:.3f} | {c['median_told_ratio']:.3f} |")


def _single_category(r: dict) -> str | None:
    """The likely cause of a single-strut miss (None: not a miss)."""
    if r["ratio"] is None or r["told_ratio"] is None:
        return "no result (the filter refused the recording)"
    if not (r["ratio"] > 1.0 or r["ratio"] > 1.1 * r["told_ratio"]):
        return None
    if r["told_ratio"] > 1.0:
        return "told also worse than the encoder (what no mode explains)"
    if not r["identified"]:
        return "mode not identified (conservative model)"
    if abs(r["identified_hz"] / r["mode_hz"] - 1) > 0.1:
        return "mode identified more than 10 % off"
    return "mode within 10 %, damping or the rest of the model off"


def _machine_category(r: dict) -> str | None:
    """The likely cause of a six-strut miss (None: not a miss)."""
    if r["position_ratio"] is None:
        return "no result"
    if not any(r[f"{a}_ratio"] > 1.0 or r[f"{a}_ratio"] > 1.1 * r[f"told_{a}_ratio"]
               for a in ("position", "orientation")):
        return None
    if r["told_position_ratio"] > 1.0 or r["told_orientation_ratio"] > 1.0:
        return "told also worse than the encoder (what no mode explains)"
    if any(s["identified"] and abs(s["identified_hz"] / s["true_hz"] - 1) > 0.1
           for s in r["struts"]):
        return "a strut's mode identified more than 10 % off"
    if any(not s["identified"] for s in r["struts"]):
        return "a strut's mode not identified (conservative model)"
    return "every mode within 10 %: damping or the rest of the model off"


def _tally(rows: list[dict], category) -> list[str]:
    counts: dict[str, int] = {}
    for r in rows:
        c = category(r)
        if c is not None:
            counts[c] = counts.get(c, 0) + 1
    return [f"- {c}: {n}" for c, n in sorted(counts.items(), key=lambda kv: -kv[1])] or ["- none"]


def _beyond_model(r: dict) -> str:
    """What no mode explains, when even the told filter loses to the encoder."""
    if r["told_ratio"] <= 1.0:
        return ""
    floor_um = r["floor_um_s"] / (2 * np.pi * r["floor_hz"])
    return (f"; the told filter is worse than the encoder too (encoder error only "
            f"{r['encoder_um']:.2f} µm; the floor's motion, which the accelerometer reads and the "
            f"laser does not, {floor_um:.2f} µm rms)")


def _single_misses(single: list[dict]) -> list[str]:
    lines = []
    for r in single:
        if r["ratio"] is None or r["told_ratio"] is None:
            lines.append(f"- seed {r['seed']} ({r['kind']}): no result: {r['error']}. True mode "
                         f"{r['mode_hz']:.1f} Hz / damping {r['damping']:.4f}; "
                         f"{r['sample_rate_hz']:.0f} Hz DAQ, accelerometer "
                         f"{r['accel_bandwidth_hz']:.0f} Hz order {r['accel_order']} with "
                         f"{r['accel_noise_mg']:.1f} mg environmental noise, floor "
                         f"{r['floor_um_s']:.0f} µm/s at {r['floor_hz']:.0f} Hz; identification: "
                         f"{r['cause']}")
            continue
        worse, far = r["ratio"] > 1.0, r["ratio"] > 1.1 * r["told_ratio"]
        if not (worse or far):
            continue
        what = " and ".join(w for w, hit in (("worse than the encoder", worse),
                                             ("beyond 10 % of told", far)) if hit)
        ident = f"{r['identified_hz']:.1f} Hz" if r["identified"] else "not identified"
        lines.append(
            f"- seed {r['seed']} ({r['kind']}): {what}: ratio {r['ratio']:.3f}, told "
            f"{r['told_ratio']:.3f}, encoder {r['encoder_um']:.2f} µm. True mode "
            f"{r['mode_hz']:.1f} Hz / damping {r['damping']:.4f}, identified {ident}; "
            f"{r['sample_rate_hz']:.0f} Hz DAQ, peak {r['peak_speed_mm_s']:.0f} mm/s (lead error "
            f"up to {r['lead_error_hz']:.0f} Hz), stroke {r['stroke_mm']:.0f} mm, servo "
            f"{r['servo_bandwidth_hz']:.0f} Hz/{r['servo_damping']:.2f}, accelerometer "
            f"{r['accel_bandwidth_hz']:.0f} Hz order {r['accel_order']}, floor "
            f"{r['floor_um_s']:.0f} µm/s at {r['floor_hz']:.0f} Hz, guarded rows "
            f"{r['guarded_rows']}. Cause: {r['cause']}" + _beyond_model(r))
    return lines or ["- none"]


def _struts_text(r: dict) -> str:
    parts = []
    for s in r["struts"]:
        got = f"{s['identified_hz']:.1f}" if s["identified"] else "not id."
        parts.append(f"{s['true_hz']:.0f}→{got}")
    return ", ".join(parts)


def _strut_line(s: dict) -> str:
    faults = ", ".join(f"{k} {v} rows" for k, v in s["faults"].items())
    return (f"strut {s['strut']} (length error {s['length_ratio']:.2f}× its encoder's, told "
            f"{s['told_length_ratio']:.2f}×{'; faults found: ' + faults if faults else ''}): "
            f"{s['cause']}")


def _length_ratios(r: dict) -> str:
    return " ".join(f"{s['length_ratio']:.2f} (told {s['told_length_ratio']:.2f})"
                    for s in r["struts"])


def _machine_misses(six: list[dict]) -> list[str]:
    lines = []
    for r in six:
        if r["position_ratio"] is None:
            lines.append(f"- seed {r['seed']} ({r['kind']}, {r['sample_rate_hz']:.0f} Hz DAQ): "
                         f"no result: {r['error']}")
            continue
        checks = [(f"{axis} worse than the encoder", r[f"{axis}_ratio"] > 1.0)
                  for axis in ("position", "orientation")]
        checks += [(f"{axis} beyond 10 % of told",
                    r[f"{axis}_ratio"] > 1.1 * r[f"told_{axis}_ratio"])
                   for axis in ("position", "orientation")]
        what = [w for w, hit in checks if hit]
        if not what:
            continue
        causes = [_strut_line(s) for s in r["struts"]
                  if not s["identified"] or abs(s["identified_hz"] / s["true_hz"] - 1) > 0.1
                  or s["length_ratio"] > max(1.0, 1.1 * s["told_length_ratio"])]
        lines.append(
            f"- seed {r['seed']} ({r['kind']}, {r['size_mm']:.0f} mm at {r['feed_mm_s']:.0f} "
            f"mm/s, {r['sample_rate_hz']:.0f} Hz DAQ, floor {r['floor_um_s']:.0f} µm/s at "
            f"{r['floor_hz']:.0f} Hz): {', '.join(what)}: position {r['position_ratio']:.3f} "
            f"(told {r['told_position_ratio']:.3f}), orientation {r['orientation_ratio']:.3f} "
            f"(told {r['told_orientation_ratio']:.3f}); modes true→identified [Hz] "
            f"{_struts_text(r)}; peak strut speed "
            f"{max(s['peak_speed_mm_s'] for s in r['struts']):.0f} mm/s; fused length error / "
            f"encoder's per strut {_length_ratios(r)}. Causes: "
            + ("; ".join(causes) if causes else "every strut's mode identified within 10 %"))
    return lines or ["- none"]


def _fast_table(fast: list[dict]) -> list[str]:
    lines = ["| seed | path | peak strut speed [mm/s] | modes true→identified [Hz] | position "
             "id. / told | orientation id. / told | unflagged rows beyond 5σ | e/σ RMS (x y z "
             "rx ry rz) | flagged |", "|---|---|---:|---|---|---|---:|---|---:|"]
    for r in fast:
        if "error" in r:
            lines.append(f"| {r['seed']} | {r['path']} | no result: {r['error']} | | | | | | |")
            continue
        speed = max(s["peak_speed_mm_s"] for s in r["struts"])
        z = " ".join(f"{v:.2f}" for v in r["z_rms"])
        lines.append(f"| {r['seed']} | {r['path']} | {speed:.0f} | {_struts_text(r)} | "
                     f"{r['position_ratio']:.3f} / {r['told_position_ratio']:.3f} | "
                     f"{r['orientation_ratio']:.3f} / {r['told_orientation_ratio']:.3f} | "
                     f"{r['beyond_5_sigma']} of {r['unflagged_rows']} | {z} | "
                     f"{r['flagged_rows']} |")
    return lines


def _fast_summary(runs: list[dict]) -> str:
    fast = [r for r in runs if "error" not in r]
    errs = [abs(s["identified_hz"] / s["true_hz"] - 1) for r in fast for s in r["struts"]
            if s["identified"]]
    n_id = len(errs)
    within = sum(e <= 0.1 for e in errs)
    worse = sum(r["position_ratio"] > 1.0 or r["orientation_ratio"] > 1.0 for r in fast)
    beyond = sum(r["beyond_5_sigma"] for r in fast)
    rows = sum(r["unflagged_rows"] for r in fast)
    failed = f" ({len(runs) - len(fast)} runs gave no result)" if len(runs) > len(fast) else ""
    return (f"Modes{failed}: {n_id} of {6 * len(fast)} strut-runs identified, {within} of them within "
            f"10 % of the truth (the others run the conservative model). Fused worse than the "
            f"encoder (position or orientation) on {worse} of {len(fast)} runs. Unflagged rows "
            f"beyond {SIGMAS:.0f}σ: {beyond} of {rows}.")


def _markdown(single: list[dict], six: list[dict], fast: list[dict], summary: dict,
              command: str, seconds: float) -> str:
    lines = ["# Randomised twins over the widened ranges (no model file, causal)", "",
             f"`{command}`, {seconds / 60:.1f} min on a shared 2-core machine "
             "(OPENBLAS_NUM_THREADS=1). Drawn: " + _range_text() + ". Moves: slow, gentle, "
             "fast and reversing in turn (`hexapod.twin.randomised_motion`); backlash, lead "
             "error, bias, tilt and scale error as the default ranges. Single struts through "
             "`hexapod strut`'s identification and filter; machines (default geometry) through "
             "`hexapod estimate`'s evaluation. Ratio: fused / encoder-only error (std of the "
             "strut-end position vs the laser; TCP RMS position or orientation after the "
             "warm-up). Told: the same filter told the true mode and damping "
             "(`bench_identification_safety`'s and `bench_identify`'s definitions: on a strut "
             "the identified model with the true mode and damping, on a machine "
             "`told_settings`).", "",
             "| case | runs | worse than encoder (goal 0) | no result (the command exits with "
             "an error) | within 10 % of told (goal ≥ 90 %) | median ratio | worst ratio | median "
             "told ratio |", "|---|---:|---:|---:|---:|---:|---:|---:|",
             _goal_line("single strut", summary["single_strut"]),
             _goal_line("six struts, position", summary["six_position"]),
             _goal_line("six struts, orientation", summary["six_orientation"]),
             "", "## Single-strut misses", "",
             "Likely causes (a miss is worse than the encoder or beyond 10 % of told; the "
             "first cause that applies, in this order: no result, told also worse, mode not "
             "identified, mode more than 10 % off, the rest):", "",
             *_tally(single, _single_category), "", *_single_misses(single),
             "", "## Six-strut misses", "", "Likely causes (position or orientation):", "",
             *_tally(six, _machine_category), "", *_machine_misses(six),
             "", "## The fast-strut machine", "",
             "Base radius 1.0 m, platform 0.5 m (height, stroke, TCP offset 1.5× the "
             "default's), modes drawn in "
             f"{FAST_RANGES.mode_frequency_hz[0]:.0f}-{FAST_RANGES.mode_frequency_hz[1]:.0f} Hz, "
             "5 mm lead with a 4 µm once-per-turn lead error, 1 kHz; paths ±30 mm (1.5× the "
             "default's moves): plunge along z, an oblique line with a 1.5° tilt, a 30 mm circle "
             "at 0.5 m/s. Beyond 5σ: an unflagged row after the warm-up whose largest per-axis "
             "|e/σ| exceeds 5.", "", _fast_summary(fast), "", *_fast_table(fast),
             "", "## Every run", "", "Single struts:", "",
             "| seed | kind | fs [Hz] | mode [Hz] | ζ | identified [Hz] | peak [mm/s] | floor "
             "[µm/s] | encoder [µm] | ratio | told |", "|---|---|---:|---:|---:|---:|---:|---:|"
             "---:|---:|---:|"]
    for r in single:
        got = f"{r['identified_hz']:.1f}" if r["identified"] else "not id."
        lines.append(f"| {r['seed']} | {r['kind']} | {r['sample_rate_hz']:.0f} | "
                     f"{r['mode_hz']:.1f} | {r['damping']:.4f} | {got} | "
                     f"{r['peak_speed_mm_s']:.0f} | {r['floor_um_s']:.0f} | "
                     f"{r['encoder_um']:.2f} | {_f(r['ratio'])} | {_f(r['told_ratio'])} |")
    lines += ["", "Six struts:", "",
              "| seed | kind | fs [Hz] | modes true→identified [Hz] | encoder [µm / µrad] | "
              "position id. / told | orientation id. / told | NEES |",
              "|---|---|---:|---|---|---|---|---:|"]
    for r in six:
        if r["position_ratio"] is None:
            lines.append(f"| {r['seed']} | {r['kind']} | {r['sample_rate_hz']:.0f} | no result "
                         "| | | | |")
            continue
        lines.append(f"| {r['seed']} | {r['kind']} | {r['sample_rate_hz']:.0f} | "
                     f"{_struts_text(r)} | {r['encoder_um']:.1f} / {r['encoder_urad']:.1f} | "
                     f"{r['position_ratio']:.3f} / {r['told_position_ratio']:.3f} | "
                     f"{r['orientation_ratio']:.3f} / {r['told_orientation_ratio']:.3f} | "
                     f"{r['nees']:.2f} |")
    return "\n".join(lines)


def _render() -> int:
    """The markdown of ``widened_twins.json`` written again (same figures, no new run)."""
    figures = json.loads((RESULTS / "widened_twins.json").read_text())["figures"]
    markdown = _markdown(figures["single_strut"], figures["six_struts"], figures["fast_struts"],
                         figures["summary"], "python -m benchmarks.bench_widened_twins",
                         figures["seconds"])
    (RESULTS / "widened_twins.md").write_text(markdown.rstrip() + "\n")
    print(markdown)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--single", type=int, default=50, help="single-strut twins")
    parser.add_argument("--six", type=int, default=50, help="six-strut twins")
    parser.add_argument("--render", action="store_true",
                        help="rewrite the markdown from the figures of the last full run's JSON")
    parser.add_argument("--quick", type=int, default=None, metavar="N",
                        help="smoke test: N of each kind and one fast-machine run")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    if args.render:
        return _render()
    n_single, n_six = (args.quick, args.quick) if args.quick else (args.single, args.six)
    fast_seeds, fast_paths = (FAST_SEEDS[:1], PATH_NAMES[:1]) if args.quick else (FAST_SEEDS,
                                                                                   PATH_NAMES)
    config = load_config(None)
    settings = EstimatorSettings.from_config(config)
    started = time.perf_counter()
    single, six = [], []
    # Thousands of small products per likelihood: a threaded BLAS only wakes threads.
    with threadpool_limits(limits=1, user_api="blas"):
        for i, seed in enumerate(range(n_single)):
            single.append(single_strut(seed, config))
            r = single[-1]
            _note(f"[single {i + 1}/{n_single}] seed {seed} {r['kind']}: ratio {_f(r['ratio'])}, "
                  f"told {_f(r['told_ratio'])} ({time.perf_counter() - started:.0f} s)")
        hexapod = Hexapod.default()
        solver = ForwardSolver.from_model(hexapod.model, home=hexapod.geometry.home_pose)
        for i, seed in enumerate(range(n_six)):
            six.append(six_struts(seed, hexapod, solver, settings))
            r = six[-1]
            _note(f"[six {i + 1}/{n_six}] seed {seed} {r['kind']} {r['sample_rate_hz']:.0f} Hz: "
                  f"position {_f(r['position_ratio'])} (told {_f(r['told_position_ratio'])}), "
                  f"orientation {_f(r['orientation_ratio'])} "
                  f"({time.perf_counter() - started:.0f} s)")
        fast = fast_struts(fast_seeds, fast_paths, settings, progress=lambda r: _note(
            f"[fast] seed {r['seed']} {r['path']}: " + (r["error"] if "error" in r else
            f"position {r['position_ratio']:.3f}, orientation {r['orientation_ratio']:.3f}, "
            f"beyond 5σ {r['beyond_5_sigma']}") + f" ({time.perf_counter() - started:.0f} s)"))
    seconds = time.perf_counter() - started
    summary = _summary(single, six)
    command = "python -m benchmarks.bench_widened_twins" + (f" --quick {args.quick}"
                                                           if args.quick else "")
    markdown = _markdown(single, six, fast, summary, command, seconds)
    name = "widened_twins_quick" if args.quick else "widened_twins"  # a smoke test keeps the full figures
    path = write_results(name, {"summary": summary, "seconds": seconds,
                                           "single_strut": single, "six_struts": six,
                                           "fast_struts": fast}, markdown)
    print(markdown)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
