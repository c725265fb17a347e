"""Length units at the edges: the factor that turns a user's table into metres.

Everything inside the project is SI; functions that read a user's numbers take
``units=`` and convert once, here.
"""

from __future__ import annotations

from hexapod.errors import ConfigError

#: Metres per unit.
LENGTH_UNITS: dict[str, float] = {
    "m": 1.0,
    "mm": 1e-3,
    "um": 1e-6,
    "inch": 0.0254,
}


def length_factor(units: str) -> float:
    """Metres per ``units`` (one of :data:`LENGTH_UNITS`); ``ConfigError`` otherwise."""
    try:
        return LENGTH_UNITS[units]
    except (KeyError, TypeError):
        raise ConfigError(f"units: {units!r}; expected one of {sorted(LENGTH_UNITS)}") from None
