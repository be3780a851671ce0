"""SI units of the FMU variables: each unit's exponents of the SI base units.

A variable's unit is the first bracketed word of its description (``"deck mass M_D
[kg]"`` is in kg); ``[-]`` is dimensionless and carries no unit. The model descriptions
(``UnitDefinitions``) and the system files (``ssd:Units``) are written from this table.
"""

from __future__ import annotations

import re

#: unit name -> exponents of the SI base units (FMI 2.0 ``BaseUnit`` attributes; ``factor``
#: scales a unit to them)
UNITS = {
    "m": {"m": 1},
    "s": {"s": 1},
    "kg": {"kg": 1},
    "kg m^2": {"kg": 1, "m": 2},
    "rad": {"rad": 1},
    "deg": {"rad": 1, "factor": 0.017453292519943295},  # pi / 180 rad
    "m/s": {"m": 1, "s": -1},
    "m/s^2": {"m": 1, "s": -2},
    "rad/s": {"rad": 1, "s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N/s": {"kg": 1, "m": 1, "s": -3},
    "N/s^2": {"kg": 1, "m": 1, "s": -4},
    "N m/s^2": {"kg": 1, "m": 2, "s": -4},
    "N/m": {"kg": 1, "s": -2},
    "N s/m": {"kg": 1, "s": -1},
    "rad/s^2": {"rad": 1, "s": -2},
    "N m": {"kg": 1, "m": 2, "s": -2},
    "N m/s": {"kg": 1, "m": 2, "s": -3},
    "N m s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
}

_BRACKET = re.compile(r"\[([^\]]+)\]")


def unit_of(description: str) -> str | None:
    """The unit named in a description, None for none or ``[-]``; a ValueError for a
    unit missing from :data:`UNITS` (so that a new variable cannot go out without one)."""
    found = _BRACKET.search(description or "")
    if found is None or found.group(1) == "-":
        return None
    unit = found.group(1)
    if unit not in UNITS:
        raise ValueError(f"unit [{unit}] of {description!r} is not one of {sorted(UNITS)}")
    return unit
