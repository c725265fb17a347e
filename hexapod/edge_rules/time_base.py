"""The time base at the edge: which step is regular, irregular, a gap, or refused.

One rule for every reader of time: the CSV/npz reader (:func:`check_time`),
the batch pass (:func:`hexapod.pipeline.edge.recording_samples`) and the
streaming :meth:`hexapod.pipeline.PoseEstimator.step` all call
:func:`classify_steps` with the same :class:`TimeRules`, so a file the
estimator accepts is never refused by the reader, nor the other way round.
Only a time that does not increase (or is not finite) is refused: real
acquisition loops jitter and drop samples, and the estimator discretises every
step with its own length and restarts its filters across a gap.

The numbers are the ``[estimator]`` keys ``dt_tolerance`` and
``max_gap_factor`` of the model file (``hexapod/data/default.toml`` ships
them); the nominal period of a recording is its median step.
"""

from __future__ import annotations

import functools
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from estimation.errors import ConfigError, DataError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: Added to ``dt_tolerance``: timestamps written to a file in decimal are rounded
#: to about 1e-6 of the period, which must not turn a nominal step irregular.
TIMESTAMP_ROUNDING = 1e-6
#: A step's filter model is discretised at its length rounded to this fraction
#: of itself (a 1 ms step to 1 ns: under 1 nm of position at 1 m/s), so a
#: jittered clock reuses a few models instead of discretising every step.
DT_RESOLUTION = 1e-6
#: The allowed ``[low, high)`` of each time rule (``max_gap_factor`` also
#: at least ``1 + dt_tolerance``: a gap is never a regular step).
RULE_RANGES: dict[str, tuple[float, float]] = {
    "dt_tolerance": (0.0, 0.5),
    "max_gap_factor": (1.0, math.inf),
}
_SHIPPED = Path(__file__).resolve().parents[1] / "data" / "default.toml"


@functools.lru_cache(maxsize=1)
def _shipped() -> dict[str, Any]:
    with _SHIPPED.open("rb") as f:
        table = tomllib.load(f)["estimator"]
    return {name: table[name] for name in RULE_RANGES}


@dataclass(frozen=True)
class TimeRules:
    """How far a step may depart from the nominal period ``dt``.

    Attributes
    ----------
    dt_tolerance
        A step within ``dt·(1 ± dt_tolerance)`` is ordinary jitter; others
        are irregular (flagged ``TIME_IRREGULAR``).
    max_gap_factor
        A step longer than this many periods is a gap: the filters restart
        after it (flagged ``RESTART`` and ``TIME_IRREGULAR``).
    """

    dt_tolerance: float
    max_gap_factor: float

    def __post_init__(self) -> None:
        check_rule_values(self.dt_tolerance, self.max_gap_factor, owner="TimeRules")

    @classmethod
    def shipped(cls) -> TimeRules:
        """The rules of the shipped model file (``[estimator]`` of ``default.toml``)."""
        return cls(**_shipped())

    def longest_step(self, dt: float) -> float:
        """The longest step [s] after which the filters go on (longer: a gap)."""
        return self.max_gap_factor * dt


def check_rule_values(dt_tolerance: object, max_gap_factor: object, *, owner: str) -> None:
    """Raise ``ConfigError`` naming ``owner.field``, its value and the range, if a rule is bad."""
    for name, value in (("dt_tolerance", dt_tolerance), ("max_gap_factor", max_gap_factor)):
        low, high = RULE_RANGES[name]
        if isinstance(value, bool) or not (isinstance(value, (int, float)) and math.isfinite(value)
                                           and low <= value < high):
            raise ConfigError(f"{owner}.{name}: {value!r}; expected a number in [{low}, {high})")
    if max_gap_factor < 1.0 + dt_tolerance:  # type: ignore[operator]
        raise ConfigError(f"{owner}.max_gap_factor: {max_gap_factor!r}; expected >= 1 + "
                          f"dt_tolerance = {1.0 + dt_tolerance:g} (a gap is never a regular step)")  # type: ignore[operator]


def classify_steps(steps: Any, dt: float, rules: TimeRules) -> tuple[Any, Any, Any]:
    """``(refused, gap, irregular)`` of time steps ``steps`` [s] against the period ``dt`` [s].

    ``steps`` is one float (a stream's step) or an ``(N,)`` array (a
    recording's); the three results are bools or ``(N,)`` bool arrays.
    ``refused``: not a step forward (``<= 0`` or NaN: the time does not
    increase). ``gap``: longer than :meth:`TimeRules.longest_step`.
    ``irregular``: a gap, or off ``dt`` by more than ``dt_tolerance`` (plus
    :data:`TIMESTAMP_ROUNDING`) of it. Plain operators only, so a float costs
    no array and both callers get the same comparisons bit for bit.
    """
    refused = ~(steps > 0.0) if isinstance(steps, np.ndarray) else not steps > 0.0
    gap = steps > rules.longest_step(dt)
    irregular = gap | (abs(steps - dt) > (rules.dt_tolerance + TIMESTAMP_ROUNDING) * dt)
    return refused, gap, irregular


def _decade(dt: float) -> float:
    """The power of ten at or below ``dt`` > 0, exactly (``log10`` may be an ulp off)."""
    e = math.floor(math.log10(dt))
    if 10.0 ** e > dt:
        e -= 1
    elif 10.0 ** (e + 1) <= dt:
        e += 1
    return 10.0 ** e


def step_key(dt: Any) -> Any:
    """``dt`` [s] (a float or an array) rounded to :data:`DT_RESOLUTION` of itself.

    The length a step's filter model is discretised with, and the key it is
    cached under, by the streaming step and the batch pass alike (an array
    gets exactly the keys its steps get one by one).
    """
    if isinstance(dt, np.ndarray):
        decades, where = np.unique(np.floor(np.log10(dt)), return_inverse=True)
        # One exact decade per distinct log10 (its neighbours' too, where log10 is an ulp off).
        table = {e: _decade(10.0 ** e) for e in (*decades - 1, *decades, *decades + 1)}
        scale = np.array([table[e] for e in decades])[where.reshape(dt.shape)]
        off = dt < scale
        if off.any():
            scale[off] = [_decade(v) for v in dt[off]]
        off = dt >= 10.0 * scale
        if off.any():
            scale[off] = [_decade(v) for v in dt[off]]
        return np.round(dt / scale / DT_RESOLUTION) * DT_RESOLUTION * scale
    scale = _decade(dt)
    return round(dt / scale / DT_RESOLUTION) * DT_RESOLUTION * scale


@dataclass(frozen=True)
class TimeBase:
    """What :func:`check_time` found in a time column (rows are 1-based data rows).

    Attributes
    ----------
    median_step
        Median step [s]: the recording's nominal period.
    max_jitter
        Largest relative departure of a regular step from the median.
    gaps
        ``(row, step)`` of each irregular step longer than the period: the
        row after it and the step [s] before it (gaps that restart the
        filters included).
    restarts
        Rows after a gap of over ``max_gap_factor`` periods, where the filters restart.
    short
        ``(row, step)`` of each irregular step shorter than the period.
    """

    median_step: float
    max_jitter: float
    gaps: tuple[tuple[int, float], ...] = ()
    restarts: tuple[int, ...] = ()
    short: tuple[tuple[int, float], ...] = ()

    @property
    def irregular_rows(self) -> tuple[int, ...]:
        """Every row after an irregular step (flagged ``TIME_IRREGULAR`` by the estimator)."""
        return tuple(sorted([row for row, _ in self.gaps] + [row for row, _ in self.short]))

    def notes(self, source: str) -> tuple[str, ...]:
        """One line per kind of irregular step found (none for a regular time base)."""
        lines = []
        if self.gaps:
            row, step = max(self.gaps, key=lambda gap: gap[1])
            lines.append(f"{source}: {len(self.gaps)} gap(s) in column 't' accepted, the longest "
                         f"{step * 1e3:.6g} ms ({step / self.median_step:.3g} median steps) "
                         f"before row {row}")
        if self.restarts:
            lines.append(f"{source}: the filters restart after {len(self.restarts)} gap(s) of over "
                         f"max_gap_factor periods in column 't', the first before row "
                         f"{self.restarts[0]} (flagged RESTART)")
        if self.short:
            row, step = min(self.short, key=lambda short: short[1])
            lines.append(f"{source}: {len(self.short)} short step(s) in column 't' accepted, the "
                         f"shortest {step * 1e3:.6g} ms ({step / self.median_step:.3g} median "
                         f"steps) before row {row} (flagged TIME_IRREGULAR)")
        return tuple(lines)


def _numbers(t: Any, source: str) -> np.ndarray:
    try:
        return np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise DataError(f"{source}: column 't' is not numeric ({type(t).__name__}); "
                        "expected an (N,) array of numbers") from None


def check_time(t: Any, source: str = "<memory>", *, rules: TimeRules | None = None) -> TimeBase:
    """Check the time column ``t`` ``(N,)`` [s] of a recording and classify its steps.

    The nominal period is the median step; each step is judged by
    :func:`classify_steps` with ``rules`` (default: the shipped
    :meth:`TimeRules.shipped`), exactly as the estimator will judge it.

    Raises
    ------
    DataError
        Naming the 1-based row: fewer than 2 rows, a non-finite time, or a
        step that is not forward (time going backwards or a duplicated row).
    """
    rules = TimeRules.shipped() if rules is None else rules
    t = _numbers(t, source)
    if t.ndim != 1:
        raise DataError(f"{source}: t has shape {t.shape}; expected (N,)")
    if t.shape[0] < 2:
        raise DataError(f"{source}: {t.shape[0]} row(s); expected at least 2 samples")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise DataError(f"{source}: row {bad[0] + 1}, column 't': {t[bad[0]]} sample; expected a "
                        "finite time in s")
    steps = np.diff(t)
    median = float(np.median(steps))
    refused, gap, irregular = classify_steps(steps, median, rules)
    if refused.any():
        k = int(np.flatnonzero(refused)[0])
        kind = "duplicated row" if steps[k] == 0.0 else "time goes backwards"
        raise DataError(f"{source}: row {k + 2}, column 't': {float(t[k + 1])!r} s after "
                        f"{float(t[k])!r} s ({kind}); expected strictly increasing time")
    regular = np.abs(steps[~irregular] / median - 1.0)
    long = np.flatnonzero(irregular & (steps > median))
    short = np.flatnonzero(irregular & (steps < median))
    return TimeBase(
        median_step=median,
        max_jitter=float(regular.max()) if regular.size else 0.0,
        gaps=tuple((int(k) + 2, float(steps[k])) for k in long),
        restarts=tuple(int(k) + 2 for k in np.flatnonzero(gap)),
        short=tuple((int(k) + 2, float(steps[k])) for k in short),
    )


#: Slowest and fastest plausible sample rates of a PKM data stream [Hz]: sensor
#: fusion needs the accelerometer's band (hundreds of Hz), servo rates are
#: 1-20 kHz; nothing slower is a dynamic stream, nothing faster a strut DAQ.
MIN_RATE_HZ = 10.0
MAX_RATE_HZ = 1e6
#: Seconds per time unit a recording may be written in (``--time-units``).
TIME_UNITS: dict[str, float] = {"s": 1.0, "ms": 1e-3, "us": 1e-6}


def check_time_unit(t: np.ndarray, *, column: str = "t", source: str = "<memory>") -> None:
    """Raise if the median step of ``t`` cannot be seconds: its rate outside
    [:data:`MIN_RATE_HZ`, :data:`MAX_RATE_HZ`] (so a "1 s" step is a 1 kHz stream in ms).

    Raises
    ------
    DataError
        Naming the column, the median step, the likely unit and ``--time-units``.
    """
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return
    step = float(np.median(np.diff(t)))
    if not step > 0:
        return
    low, high = 1.0 / MAX_RATE_HZ, 1.0 / MIN_RATE_HZ
    if low <= step <= high:
        return
    for unit, scale in TIME_UNITS.items():
        if unit != "s" and low <= step * scale <= high:
            raise DataError(
                f"{source}: column {column!r}: median step {step:.6g} s ({1 / step:.3g} Hz) is not "
                f"a plausible sample rate; the time looks like {unit} (a "
                f"{1 / (step * scale):.4g} Hz stream): use --time-units {unit}"
            )
    raise DataError(
        f"{source}: column {column!r}: median step {step:.6g} s ({1 / step:.3g} Hz); expected a "
        f"sample rate between {MIN_RATE_HZ:g} Hz and {MAX_RATE_HZ:g} Hz, time in seconds"
    )


__all__ = [
    "DT_RESOLUTION",
    "MAX_RATE_HZ",
    "MIN_RATE_HZ",
    "RULE_RANGES",
    "TIMESTAMP_ROUNDING",
    "TIME_UNITS",
    "TimeBase",
    "TimeRules",
    "check_rule_values",
    "check_time",
    "check_time_unit",
    "classify_steps",
    "step_key",
]
