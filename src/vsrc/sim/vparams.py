"""Checks shared by the built-in vehicles' parameter classes (:mod:`vsrc.sim.plants`)."""

from __future__ import annotations

import math

__all__ = ["check_number"]


def check_number(
    vehicle: str,
    name: str,
    value,
    unit: str,
    *,
    minimum: float = 0.0,
    inclusive: bool = False,
    maximum: float = math.inf,
    infinite: bool = False,
) -> float:
    """``value`` as a float if it is a number ``> minimum`` (``>=`` with ``inclusive``)
    and ``<= maximum``, finite unless ``infinite`` (``inf`` then means "no limit");
    else a ``ValueError`` naming the vehicle, the parameter and the value."""
    ok = not isinstance(value, bool) and isinstance(value, int | float)
    if ok:
        v = float(value)
        ok = (
            not math.isnan(v)
            and (infinite or math.isfinite(v))
            and (v >= minimum if inclusive else v > minimum)
            and v <= maximum
        )
    if not ok:
        rel = ">=" if inclusive else ">"
        bound = f"{rel} {minimum:g}" + (f" and <= {maximum:g}" if math.isfinite(maximum) else "")
        kind = "a number (inf: no limit)" if infinite else "a finite number"
        raise ValueError(f"{vehicle}: {name} must be {kind} {bound} [{unit}], got {value!r}")
    return float(value)
