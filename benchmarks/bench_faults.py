"""One strut under sensor faults and a wrong model: accuracy, detection and speed.

``python -m benchmarks.bench_faults [--struts 5]`` writes
``benchmarks/results/faults.json`` and ``faults.md``:

* wrong mode: randomised struts (modes 20-150 Hz, damping 0.01-0.08), the
  filter given 0.5x and 2x the true mode; std of position error vs the laser
  over the encoder's, with and without the consistency monitor, and the
  fraction of samples flagged ``model_mismatch``;
* faults: each kind injected into one randomised strut; fused / encoder,
  and the causal detection delay;
* speed: ``fuse_strut`` with and without monitor and detectors, the gated
  ``run_filter`` pass the previous ``fuse_strut`` made, ``detect_faults`` on
  six struts at once, and the streaming ``FaultMonitor`` per sample.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from benchmarks._results import median_seconds, write_results
from estimation.consistency.gate import NisGate
from estimation.faults import FaultMonitor, SensorFault, detect_faults
from estimation.filters import FLAGS, StrutModelSpec, fuse_strut, run_filter, strut_model
from hexapod.twin.strut_bed import StrutBedSpec, simulate_strut_bed


def _std_vs_laser(position: np.ndarray, laser: np.ndarray) -> float:
    return float(np.std((position - position[0]) - laser))


def _beds(seed: int, n: int) -> list[StrutBedSpec]:
    rng = np.random.default_rng(seed)
    return [StrutBedSpec(mode_frequency_hz=float(rng.uniform(20, 150)),
                         mode_damping=float(rng.uniform(0.01, 0.08))) for _ in range(n)]


def wrong_mode(n: int) -> list[dict[str, float]]:
    rows = []
    for seed, bed in enumerate(_beds(101, n)):
        run = simulate_strut_bed(bed, seed)
        enc = _std_vs_laser(run.encoder, run.laser)
        for scale in (1.0, 0.5, 2.0):
            spec = StrutModelSpec(mode_frequency_hz=scale * bed.mode_frequency_hz,
                                  mode_damping=bed.mode_damping)
            row = {"mode_hz": bed.mode_frequency_hz, "damping": bed.mode_damping, "scale": scale}
            for name, kw in (("monitor", {}), ("no_monitor", {"monitor": None})):
                fused = fuse_strut(run.t, run.encoder, run.accel, spec=spec,
                                   accelerometer=bed.accelerometer, temperature_c=run.temperature,
                                   encoder=bed.encoder, **kw)
                row[f"ratio_{name}"] = _std_vs_laser(fused.position, run.laser) / enc
                row[f"flagged_{name}"] = float(np.mean(fused.flags & FLAGS["model_mismatch"] > 0))
            rows.append(row)
    return rows


def faults() -> list[dict[str, float | str]]:
    bed = _beds(202, 1)[0]
    run = simulate_strut_bed(bed, 0)
    rng = np.random.default_rng(0)
    enc0 = _std_vs_laser(run.encoder, run.laser)
    bias = run.accel[:900].mean()
    sl = slice(1200, 1700)
    cases = {}
    a = run.accel.copy()
    a[sl] = a[1200]
    cases["stuck"] = (run.encoder, a, SensorFault.ACCEL_STUCK, 1200)
    a = run.accel.copy()
    a[sl] = 2 * bias - a[sl]
    cases["sign flip"] = (run.encoder, a, SensorFault.ACCEL_SIGN_FLIP, 1200)
    a = run.accel.copy()
    a[sl] = bias + 3 * (a[sl] - bias)
    cases["scale x3"] = (run.encoder, a, SensorFault.ACCEL_SCALE, 1200)
    a = run.accel.copy()
    a[1300:1340] = np.nan
    cases["NaN burst"] = (run.encoder, a, SensorFault.ACCEL_DROPOUT, 1300)
    a = run.accel.copy()
    a[1300:1340] = 0.0
    cases["zero burst"] = (run.encoder, a, SensorFault.ACCEL_DROPOUT, 1300)
    a = run.accel.copy()
    a[2050:2450] += 0.3 * rng.standard_normal(400)
    cases["noise 0.3 m/s2"] = (run.encoder, a, SensorFault.ACCEL_NOISE, 2050)
    e = run.encoder.copy()
    e[1500:1520] += 1e-4
    cases["encoder glitch 100 um"] = (e, run.accel, SensorFault.ENCODER_JUMP, 1500)
    spec = StrutModelSpec(mode_frequency_hz=bed.mode_frequency_hz, mode_damping=bed.mode_damping)
    rows = []
    for name, (enc, acc, kind, start) in cases.items():
        report = detect_faults(run.t, enc, acc, accelerometer=bed.accelerometer, encoder=bed.encoder)
        on = (report.bits & int(kind)) != 0
        fused = fuse_strut(run.t, enc, acc, spec=spec, accelerometer=bed.accelerometer,
                           temperature_c=run.temperature, encoder=bed.encoder)
        rows.append({"fault": name, "kind": kind.name,
                     "delay_ms": float(np.argmax(on[start:])) * 1e3 / bed.sample_rate_hz,
                     "ratio": _std_vs_laser(fused.position, run.laser) / enc0,
                     "encoder_ratio": _std_vs_laser(enc, run.laser) / enc0})
    return rows


def speed() -> dict[str, float]:
    bed = StrutBedSpec()
    run = simulate_strut_bed(bed, 0)
    spec = StrutModelSpec()
    args = (run.t, run.encoder, run.accel)
    kw = {"spec": spec, "accelerometer": bed.accelerometer, "temperature_c": run.temperature}
    model = strut_model(spec, 1.0 / bed.sample_rate_hz)
    x0 = np.zeros(model.dim_x)
    x0[0] = run.encoder[0]
    P0 = np.diag([1e-14, 1e-8, 1e-4, 1e-11, 1e-6, 1e-12, 1e-8, 1e-4])
    z = np.stack([run.encoder, run.accel], axis=-1)
    gate = NisGate(1).threshold
    enc6 = np.stack([run.encoder] * 6)
    acc6 = np.stack([run.accel] * 6)
    monitor = FaultMonitor(bed.accelerometer, dt=1.0 / bed.sample_rate_hz, encoder=bed.encoder)
    n_stream = 500

    def stream() -> None:
        for k in range(n_stream):
            monitor.update(run.t[k] + stream.offset, enc6[:, k], acc6[:, k])
        stream.offset += n_stream / bed.sample_rate_hz

    stream.offset = 0.0
    n = run.t.size
    out = {
        "samples": n,
        "fuse_strut_s": median_seconds(lambda: fuse_strut(*args, **kw), repeats=3),
        "fuse_strut_no_monitor_s": median_seconds(lambda: fuse_strut(*args, **kw, monitor=None),
                                                  repeats=3),
        "run_filter_gated_s": median_seconds(lambda: run_filter(model, z, x0, P0, gate=gate),
                                             repeats=3),
        "detect_faults_6_struts_s": median_seconds(
            lambda: detect_faults(run.t, enc6, acc6, accelerometer=bed.accelerometer), repeats=3),
    }
    out["fault_monitor_6_struts_us_per_sample"] = median_seconds(stream, repeats=3) / n_stream * 1e6
    out["fuse_strut_over_run_filter"] = out["fuse_strut_s"] / out["run_filter_gated_s"]
    return out


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--struts", type=int, default=5)
    args = parser.parse_args(argv)
    modes = wrong_mode(args.struts)
    fault_rows = faults()
    sp = speed()
    lines = [f"# One strut: wrong mode and sensor faults ({args.struts} randomised struts)", "",
             "Std of position error vs the laser / the encoder's (<= 1: no worse than the encoder).",
             "", "| mode [Hz] | damping | filter mode | with monitor | flagged | without monitor |",
             "|---|---|---|---|---|---|"]
    lines += [f"| {r['mode_hz']:.0f} | {r['damping']:.3f} | {r['scale']:g}x | "
              f"{r['ratio_monitor']:.3f} | {r['flagged_monitor']:.0%} | {r['ratio_no_monitor']:.3f} |"
              for r in modes]
    lines += ["", "| injected fault | detected as | causal delay | fused / encoder | "
              "faulty encoder / clean encoder |", "|---|---|---|---|---|"]
    lines += [f"| {r['fault']} | {r['kind']} | {r['delay_ms']:.0f} ms | {r['ratio']:.3f} | "
              f"{r['encoder_ratio']:.3f} |" for r in fault_rows]
    lines += ["", f"Speed ({sp['samples']} samples, median of 3, machine shared with other jobs): "
              f"fuse_strut {sp['fuse_strut_s']:.2f} s (monitor off {sp['fuse_strut_no_monitor_s']:.2f} s; "
              f"the gated run_filter pass alone {sp['run_filter_gated_s']:.2f} s, ratio "
              f"{sp['fuse_strut_over_run_filter']:.1f}x); detect_faults on 6 struts "
              f"{sp['detect_faults_6_struts_s'] * 1e3:.0f} ms; FaultMonitor on 6 struts "
              f"{sp['fault_monitor_6_struts_us_per_sample']:.0f} us per sample."]
    path = write_results("faults", {"struts": args.struts, "wrong_mode": modes,
                                    "faults": fault_rows, "speed": sp}, "\n".join(lines))
    print("\n".join(lines))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
