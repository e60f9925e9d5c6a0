"""The filter's options that keep R1–R3 off the walls on each built-in vehicle
(docs/vehicles.md, docs/method.md §14), and how to build the controller from them.

The paper's laws assume a vehicle whose velocity follows the command at once with
braking up to ``Params.a_max``. On a vehicle with its own velocity loop that is false,
and R1–R3 fly into walls (``make vehicles``). :class:`VehicleOptions` are the options
that make it true again: the command shaper (its acceleration ``accel``, the law's
``a_max`` set to it), the critical region on the larger of the vehicle's and the
command's speed, and a ``latency`` (plus, where needed, a ``margin``) that covers the
vehicle's lag behind the shaped command. :data:`RECOMMENDED` holds the options found
for each built-in vehicle at its default parameters, checked under the attack
programs on that vehicle by ``experiments/vehicles.py`` and ``tests/sim/
test_vehicle_safety.py``. For a vehicle of your own, find them the same way: fly the
attack programs on its model (``experiments/vehicles.py --vehicle SPEC``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from vsrc.core.params import Params
from vsrc.core.shaper import REGION_SPEEDS, Shaper

__all__ = ["PAPER", "RECOMMENDED", "RECOMMENDED3", "VehicleOptions", "recommended"]


@dataclass(frozen=True)
class VehicleOptions:
    """The filter's options for one vehicle.

    Attributes
    ----------
    a_max : float
        The law's assumed braking [m/s²] (``Params.a_max``).
    latency : float
        The law's latency [s] (``Params.latency``): the vehicle's lag behind the command.
    margin : float
        The critical region's margin [m] (``Params.margin``).
    shaper : Shaper or None
        The command shaper (its ``accel`` should be ``a_max``).
    region_speed : str
        ``"current"`` (the paper's) or ``"max"``.
    vehicle_accel : float
        The largest acceleration the vehicle reaches [m/s²] (its step response,
        docs/vehicles.md), used by :meth:`seen_late`.
    """

    a_max: float = 35.0
    latency: float = 0.0
    margin: float = 0.0
    shaper: Shaper | None = None
    region_speed: str = "current"
    vehicle_accel: float = 35.0

    def __post_init__(self):
        if self.region_speed not in REGION_SPEEDS:
            raise ValueError(
                f"region_speed must be one of {', '.join(REGION_SPEEDS)}, got {self.region_speed!r}"
            )
        self.params()  # checks the numbers
        a = self.vehicle_accel
        if isinstance(a, bool) or not isinstance(a, int | float) or not math.isfinite(a) or a <= 0:
            raise ValueError(f"vehicle_accel must be a finite number > 0 [m/s²], got {a!r}")

    def seen_late(self, delay: float) -> VehicleOptions:
        """These options for a filter that sees the vehicle's state ``delay`` seconds
        late (a slow state estimate, a link, a sensor's latency).

        In ``delay`` the vehicle moved on by what its seen velocity carries it, plus at
        most ``vehicle_accel·delay²/2`` by accelerating, and its velocity changed by at
        most ``vehicle_accel·delay``, in any direction. So ``latency`` grows by ``delay``
        (the spine by ``|V|·delay``: where the seen velocity carried it), ``margin`` by
        ``vehicle_accel·delay²`` (twice the position it can gain: the second half for
        the velocity it gained, which the region built on the old velocity does not
        see; with the first half alone, ``px4-like``'s R2 touched a wall in one of 228
        attack programs under a 0.1 s delay, 19 mm deep), and the region is built on
        the larger of the seen and the commanded speed (the command last sent is not
        late). docs/method.md §14.
        """
        d = delay
        if isinstance(d, bool) or not isinstance(d, int | float) or not math.isfinite(d) or d < 0:
            raise ValueError(f"delay must be a finite number >= 0 [s], got {d!r}")
        return dataclasses.replace(
            self,
            latency=self.latency + d,
            margin=self.margin + self.vehicle_accel * d * d,
            region_speed="max",
        )

    def params(self, base: Params | None = None) -> Params:
        """``base`` (Table I's defaults) with this vehicle's ``a_max``, ``latency`` and
        ``margin``."""
        return dataclasses.replace(
            Params() if base is None else base,
            a_max=self.a_max,
            latency=self.latency,
            margin=self.margin,
        )

    def controller_options(self) -> dict:
        """The keyword arguments of :class:`~vsrc.RateController` besides the params."""
        return {"shaper": self.shaper, "region_speed": self.region_speed}


PAPER = VehicleOptions()
"""The paper's options: Table I's ``a_max`` = 35 m/s², no latency, no shaper."""

RECOMMENDED: dict[str, VehicleOptions] = {
    "point-mass": PAPER,
    "lag": VehicleOptions(
        a_max=9.0, latency=0.25, shaper=Shaper(9.0), region_speed="max", vehicle_accel=9.8
    ),
    "px4-like": VehicleOptions(
        a_max=2.0,
        latency=0.5,
        margin=0.05,
        shaper=Shaper(2.0),
        region_speed="max",
        vehicle_accel=3.1,
    ),
    "rotorpy:hummingbird": VehicleOptions(
        a_max=8.0, latency=0.3, shaper=Shaper(8.0), region_speed="max", vehicle_accel=9.8
    ),
}
"""Options for each built-in vehicle at its default parameters (docs/vehicles.md)."""


RECOMMENDED3: dict[str, VehicleOptions] = {
    "rotorpy:hummingbird": dataclasses.replace(RECOMMENDED["rotorpy:hummingbird"], margin=0.03),
}
"""Options for a built-in vehicle's 3D form (:mod:`vsrc.sim.vehicles3d`) where the 2D
ones do not keep it off the surfaces (docs/vehicles.md, "In 3D"); the others fly
their 2D options. The Hummingbird's 2D options let R1–R3 touch in 9 of 1,173 attack
trials in the 3D worlds (to −9.2 mm); a 3 cm margin keeps it off."""


def recommended(vehicle: str, dims: int = 2) -> VehicleOptions:
    """The recommended options for a built-in vehicle's name: :data:`RECOMMENDED`'s, or
    in 3D (``dims=3``) :data:`RECOMMENDED3`'s where it has some (``ValueError`` naming
    the vehicles it has, or a bad ``dims``)."""
    if dims not in (2, 3):
        raise ValueError(f"dims must be 2 or 3, got {dims!r}")
    if dims == 3 and vehicle in RECOMMENDED3:
        return RECOMMENDED3[vehicle]
    try:
        return RECOMMENDED[vehicle]
    except KeyError:
        raise ValueError(
            f"no recommended options for vehicle {vehicle!r}; known: {', '.join(RECOMMENDED)}"
        ) from None
