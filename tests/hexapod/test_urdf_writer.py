"""The shipped URDF is generated, loads in Pinocchio and passes check_urdf."""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
import sys

import numpy as np
import pytest

from hexapod import HexapodGeometry, shipped_urdf_path
from hexapod.cli.main import main
from hexapod.model import Hexapod
from hexapod.urdf_writer import closures_path, generate_closures, generate_urdf, write_urdf

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def test_shipped_urdf_is_regenerated_identically(tmp_path):
    shipped = shipped_urdf_path()
    out = tmp_path / "hexapod.urdf"
    assert main(["urdf", "--out", str(out)]) == 0
    assert out.read_text() == shipped.read_text(), "urdf/hexapod.urdf was edited by hand: run `make urdf`"
    assert closures_path(out).read_text() == closures_path(shipped).read_text()


def test_generation_is_deterministic():
    g = HexapodGeometry.default()
    assert generate_urdf(g) == generate_urdf(g)
    assert generate_closures(g) == generate_closures(g)


def _sidecar_geometries() -> list[HexapodGeometry]:
    default = HexapodGeometry.default()
    d = default.to_dict()
    return [
        default,
        # Spherical-spherical legs, a 6-3 platform (one joint shared by two legs), length offsets.
        HexapodGeometry.symmetric(base_radius=0.6, platform_radius=0.35, base_pair_angle=20.0,
                                  platform_pair_angle=0.0, home_height=1.0, length_min=0.8,
                                  length_max=1.4, base_cone=d["base_cone_deg"],
                                  platform_cone=d["platform_cone_deg"], degrees=True,
                                  joint_types="SS"),
        dataclasses.replace(default, length_offset=np.array([0.1, 0.2, 0.3, 0.4, 0.5, 1.0])),
    ]


@pytest.mark.parametrize("geometry", _sidecar_geometries(), ids=["default", "ss-6-3", "offsets"])
def test_sidecar_reads_back_as_written(geometry, tmp_path):
    # The sidecar is written by tomli-w; it must read as the hand-written TOML did: the six point
    # closures, and the geometry table with every number a float (a whole-number offset included).
    parsed = tomllib.loads(generate_closures(geometry))
    assert parsed["closure"] == [{"leg": i, "type": "point", "frame1": f"leg{i}_rod",
                                  "frame2": f"platform_anchor{i}"} for i in range(1, 7)]

    def floats(value):
        if isinstance(value, str):
            return value
        return [floats(v) for v in value] if isinstance(value, list) else float(value)

    expected = {key: floats(value) for key, value in geometry.to_dict().items()}
    assert parsed["geometry"] == expected

    def kinds(value):
        return [kinds(v) for v in value] if isinstance(value, list) else type(value)

    assert kinds(list(parsed["geometry"].values())) == kinds(list(expected.values()))
    assert HexapodGeometry.from_dict(parsed["geometry"]).to_dict() == geometry.to_dict()
    urdf, sidecar = write_urdf(geometry, tmp_path / "m.urdf")
    assert sidecar == closures_path(urdf)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.closures.toml", "m.urdf"]  # no temp file
    assert Hexapod.from_urdf(urdf).geometry.to_dict() == geometry.to_dict()


@pytest.mark.skipif(
    shutil.which("check_urdf") is None,
    reason="check_urdf not installed (Debian package liburdfdom-tools); `make test` installs it",
)
def test_check_urdf_reports_no_error():
    result = subprocess.run(["check_urdf", str(shipped_urdf_path())], capture_output=True, text=True,
                            check=False)
    assert "Error" not in result.stderr, result.stderr
    assert result.returncode == 0
    assert "Successfully Parsed XML" in result.stdout
