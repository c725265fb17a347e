"""Unit conversions at the edge of the signal chain: volts, g and m/s², and which one a reading is.

Everything inside the project is SI (m/s²). A recording or a data sheet may
give accelerations in g or as the sensor's output voltage; these helpers are
the only place where those units are turned into m/s² and back, and
:func:`rest_level_unit` the only place that decides, from what an
accelerometer reads at rest, whether a reading is in the unit it claims (one
strut's chain and the six-strut recording's check both call it).
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Standard gravity in m/s² (CGPM 1901, exact by definition).
STANDARD_GRAVITY: float = 9.80665
#: A rest level fits a unit within this fraction of the expected rest reading ...
REST_TOLERANCE = 0.25
#: ... or within this many m/s², whichever is wider (a strut near horizontal reads ~0).
REST_FLOOR_M_S2 = 1.0

__all__ = [
    "REST_FLOOR_M_S2",
    "REST_TOLERANCE",
    "STANDARD_GRAVITY",
    "g_to_m_s2",
    "g_to_volts",
    "m_s2_to_g",
    "rest_level_unit",
    "volts_to_g",
]


def g_to_m_s2(a_g: ArrayLike) -> NDArray[np.float64]:
    """Convert accelerations from g to m/s² (any shape)."""
    return np.asarray(a_g, dtype=float) * STANDARD_GRAVITY


def m_s2_to_g(a_m_s2: ArrayLike) -> NDArray[np.float64]:
    """Convert accelerations from m/s² to g (any shape)."""
    return np.asarray(a_m_s2, dtype=float) / STANDARD_GRAVITY


def volts_to_g(
    volts: ArrayLike, *, zero_g_v: float, sensitivity_v_per_g: float
) -> NDArray[np.float64]:
    """Convert a sensor output voltage to g: ``(V - zero_g_v) / sensitivity_v_per_g``."""
    return (np.asarray(volts, dtype=float) - zero_g_v) / sensitivity_v_per_g


def g_to_volts(
    a_g: ArrayLike, *, zero_g_v: float, sensitivity_v_per_g: float
) -> NDArray[np.float64]:
    """Convert g to the sensor output voltage: ``zero_g_v + sensitivity_v_per_g * a``."""
    return zero_g_v + sensitivity_v_per_g * np.asarray(a_g, dtype=float)


def rest_level_unit(
    level: float,
    expected_m_s2: float,
    declared: str,
    to_m_s2: Mapping[str, Callable[[float], float]],
    *,
    ruled_out: Collection[str] = (),
) -> str | None:
    """What an accelerometer's rest ``level`` says of the unit it was ``declared`` in.

    ``expected_m_s2``: what the sensor reads at rest [m/s²] (gravity along its
    axis); ``to_m_s2``: each candidate unit's (affine) converter of a reading
    to m/s², ``declared`` among them. Returns None when the level fits the
    declared unit within ``max(REST_TOLERANCE·|expected|, REST_FLOOR_M_S2)``,
    else ``"flipped"`` (it fits with the opposite sign) or the first other unit
    it fits, else None (nothing fits: a fault for the detectors, not a unit).
    A candidate is judged only where a reading truly in it would not also fit
    the declared unit (bands apart: at ~0 m/s² g and m/s² are one), and not
    if in ``ruled_out`` (e.g. volts outside the sensor's output swing).
    """
    declared_to = to_m_s2[declared]
    tolerance = max(REST_TOLERANCE * abs(expected_m_s2), REST_FLOOR_M_S2)
    if abs(declared_to(level) - expected_m_s2) <= tolerance:
        return None
    candidates: list[tuple[str, Callable[[float], float]]] = [
        ("flipped", lambda x: -declared_to(x)),
        *((unit, f) for unit, f in to_m_s2.items() if unit != declared)]
    for name, f in candidates:
        if name in ruled_out:
            continue
        # The reading a sensor truly in ``name`` gives at rest (f is affine).
        f0, f1 = f(0.0), f(1.0)
        truly = (expected_m_s2 - f0) / (f1 - f0)
        if abs(declared_to(truly) - expected_m_s2) <= 2 * tolerance:
            continue  # the two bands overlap: this level cannot tell them apart
        if abs(f(level) - expected_m_s2) <= tolerance:
            return name
    return None
