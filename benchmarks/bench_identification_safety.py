"""Identification safety on recordings this project did not make (``shared/challenge``).

Every challenge recording goes through the command a user runs, with no model
file (identification on the recording itself): ``hexapod strut`` for the
single-strut beds, ``hexapod estimate`` for the six-strut runs, causal and
``--smooth``. Reported: fused / encoder error, the identified mode against
``truth.json``, the project's filter told the true mode and damping (the
"told" figure, struts), and the per-axis RMS of e/σ on the unflagged rows
(six struts). The challenge is a test set: nothing is fitted to it here.

``python -m benchmarks.bench_identification_safety [--challenge DIR]`` →
``benchmarks/results/identification_safety.{json,md}``.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from benchmarks._results import write_results
from hexapod.io.results import PoseFlag

DEFAULT_CHALLENGE = Path(__file__).resolve().parents[2] / "shared" / "challenge"


def _run(args: list[str]) -> str:
    out = subprocess.run([sys.executable, "-m", "hexapod", *args], capture_output=True, text=True,
                         check=False)
    if out.returncode != 0:
        raise RuntimeError(f"hexapod {' '.join(args)}: exit {out.returncode}: {out.stderr[-400:]}")
    return out.stdout


def _strut(path: Path, truth: dict, tmp: Path) -> dict:
    from hexapod.cli.strut_command import fuse_recording, identify_recording
    from hexapod.config import load_config
    from hexapod.io.strut_recording import read_strut_recording

    rec = read_strut_recording(path)
    ref = rec.reference - rec.reference[0]
    enc = float(np.std(rec.encoder - rec.encoder[0] - ref))
    row: dict = {"recording": path.stem, "true_mode_hz": truth["mode_hz"], "encoder_um": enc * 1e6}
    for smooth in (False, True):
        out = tmp / f"{path.stem}{'_s' if smooth else ''}.csv"
        text = _run(["strut", str(path), "--out", str(out), *(["--smooth"] if smooth else [])])
        fused = np.genfromtxt(out, names=True, delimiter=",")
        err = float(np.std(fused["position"] - fused["position"][0] - ref))
        row["smoothed_ratio" if smooth else "causal_ratio"] = err / enc
        if not smooth:
            m = re.search(r"^strut: (.*)$", text, re.M)
            row["message"] = m.group(1) if m else ""
            row["guarded_rows"] = int(np.count_nonzero(fused["flags"].astype(int) & (1 << 13)))
    config = load_config(None)
    ident = identify_recording(rec, config)
    row["identified"] = bool(ident.excited)
    row["mode_hz"] = float(ident.spec.mode_frequency_hz) if ident.excited else None
    told = replace(ident.spec, mode_frequency_hz=truth["mode_hz"], mode_damping=truth["zeta"])
    told_fused = fuse_recording(rec, config, spec=told)
    row["told_ratio"] = float(np.std(told_fused.position - told_fused.position[0] - ref)) / enc
    return row


def _table_row(text: str, label: str) -> tuple[float, float]:
    m = re.search(rf"^{re.escape(label)}\s+([\d.]+)\s+[\d.]+\s+([\d.]+)", text, re.M)
    if m is None:
        raise RuntimeError(f"no '{label}' row in the accuracy table")
    return float(m.group(1)), float(m.group(2))


def _e_over_sigma(out: Path, rec_path: Path) -> list[float]:
    res = np.genfromtxt(out, names=True, delimiter=",")
    rec = np.genfromtxt(rec_path, names=True, delimiter=",")
    # Rows that say nothing is wrong: no flag but NO_MODEL and the bits of the struts that run
    # the conservative model (a row flagged for those alone is an estimate, within its
    # covariance like any other).
    flags = res["flags"].astype(np.int64)
    conservative = int(PoseFlag.NO_MODEL)
    if (flags & int(PoseFlag.NO_MODEL)).all():
        for i in range(6):
            bit = int(PoseFlag.strut(i))
            if (flags & bit).all():
                conservative |= bit
    ok = (flags & ~conservative) == 0
    cols_est = ["x", "y", "z", "qx", "qy", "qz", "qw"]
    cols_ref = ["ref_x", "ref_y", "ref_z", "ref_qx", "ref_qy", "ref_qz", "ref_qw"]
    est = np.stack([res[c] for c in cols_est], axis=-1)[ok]
    ref = np.stack([rec[c] for c in cols_ref], axis=-1)[ok]
    sig = np.stack([res[c] for c in ("sx", "sy", "sz", "srx", "sry", "srz")], axis=-1)[ok]
    xi = np.array([pin.log6(pin.XYZQUATToSE3(e).inverse() * pin.XYZQUATToSE3(r)).vector
                   for e, r in zip(est, ref, strict=True)])
    return [float(v) for v in np.sqrt(np.mean((xi / sig) ** 2, axis=0))]


def _hexapod(path: Path, truth: dict, tmp: Path) -> dict:
    row: dict = {"recording": path.stem, "true_modes_hz": truth["mode_hz"]}
    for smooth in (False, True):
        out = tmp / f"{path.stem}{'_s' if smooth else ''}.csv"
        text = _run(["estimate", str(path), "--out", str(out), *(["--smooth"] if smooth else [])])
        enc = _table_row(text, "encoder only (FK)")
        fused = _table_row(text, "fused, smoothed" if smooth else "fused, causal")
        key = "smoothed" if smooth else "causal"
        row[f"{key}_position_ratio"] = fused[0] / enc[0]
        row[f"{key}_orientation_ratio"] = fused[1] / enc[1]
        row[f"{key}_e_over_sigma"] = _e_over_sigma(out, path)
        if not smooth:
            row["encoder_um_urad"] = list(enc)
            row["identification"] = re.findall(r"^(strut \d: .*)$", text, re.M)
    return row


def _markdown(struts: list[dict], hexapods: list[dict]) -> str:
    lines = ["# Identification safety on the challenge recordings (no model file)", "",
             "`python -m benchmarks.bench_identification_safety`; each recording through the "
             "command a user runs, identified on itself. Ratios are fused / encoder-only error "
             "(std of position for the struts, TCP RMS for the hexapods).", "",
             "| strut bed | true mode [Hz] | identified [Hz] | encoder [µm] | causal | smoothed "
             "| told (true mode) | guarded rows |", "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in struts:
        mode = f"{r['mode_hz']:.1f}" if r["mode_hz"] else "not identified"
        lines.append(f"| {r['recording']} | {r['true_mode_hz']:.0f} | {mode} | {r['encoder_um']:.2f} "
                     f"| {r['causal_ratio']:.3f} | {r['smoothed_ratio']:.3f} | {r['told_ratio']:.3f} "
                     f"| {r['guarded_rows']} |")
    lines += ["", "| six struts | position causal / smoothed | orientation causal / smoothed "
              "| e/σ RMS per axis (x y z rx ry rz), causal, unflagged rows (a conservative "
              "strut's NO_MODEL aside) |",
              "|---|---:|---:|---|"]
    for r in hexapods:
        eos = " ".join(f"{v:.2f}" for v in r["causal_e_over_sigma"])
        lines.append(f"| {r['recording']} | {r['causal_position_ratio']:.3f} / "
                     f"{r['smoothed_position_ratio']:.3f} | {r['causal_orientation_ratio']:.3f} / "
                     f"{r['smoothed_orientation_ratio']:.3f} | {eos} |")
    lines += ["", "Identification per six-strut run:", ""]
    for r in hexapods:
        lines.append(f"- {r['recording']} (true {', '.join(f'{f:.1f}' for f in r['true_modes_hz'])} Hz):")
        lines += [f"  - {s}" for s in r["identification"]]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--challenge", type=Path, default=DEFAULT_CHALLENGE)
    args = parser.parse_args(argv)
    truth = json.loads((args.challenge / "truth.json").read_text())
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        struts = [_strut(p, truth[p.stem], tmp) for p in sorted(args.challenge.glob("strut_*.csv"))]
        hexapods = [_hexapod(p, truth[p.stem], tmp)
                    for p in sorted(args.challenge.glob("hexapod_*.csv"))]
    markdown = _markdown(struts, hexapods)
    write_results("identification_safety", {"struts": struts, "hexapods": hexapods}, markdown)
    print(markdown)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
