"""A trial in 3D, advanced one 100 Hz tick at a time (docs/worlds3d.md, "Flying"):
the paper's point mass in space, with a heading and mode-2 sticks, under the 3D law
(``RateController(..., dims=3)``), in a :class:`~vsrc.sim.world3d.World3D`.

The 2D :class:`~vsrc.engine.trial.Flight`'s rules carry over: the trial starts at the
first non-zero stick, a button press inside the current target's sphere advances to
the next, the last one ends it. What is 3D:

- **Sticks (mode 2).** ``Sticks(forward, right, climb, yaw)``, each in [-1, 1]: the
  right stick's forward and right in the body frame, the left stick's up/down for climb
  and sideways for the yaw rate (``yaw·max_yaw_rate``). The horizontal part is limited to
  the unit disc (as PX4's manual position mode limits the stick to unit length) and then
  rotated by the heading into the world frame; the law sees ``(x, y, climb)``. With the
  disc no axis leaves [-1, 1] after the rotation, so the law's per-axis clip never acts
  and the command turns with the heading: the law does not depend on yaw (tested).
- **Obstacles.** The perfect map (:func:`~vsrc.sim.world3d.obstacle_points3`, the
  exact closest points and a 10 cm lattice, within the law's reach, or within
  :data:`BASELINE_RANGE` for a baseline's 3D form) every tick, or a 3D sensor
  (:class:`~vsrc.sim.sensors3d.Lidar3D`, :class:`~vsrc.sim.sensors3d.DepthCamera`)
  at its rate, its scan handed to the controller with its time (the stale-data stop).
- **Vehicle.** The paper's point mass in space, ``|ΔV| ≤ a_max·dt`` (``a_max`` 35
  m/s², as :class:`~vsrc.sim.plants.PointMassParams`), or a built-in vehicle's 3D form
  by its spec (:mod:`vsrc.sim.vehicles3d`: ``lag``, ``px4-like``, ``rotorpy:SET``).
- **Surfaces.** Ghost surfaces (``walls="ghost"``, the default) do not stop it: a contact
  is a tick whose centre is closer than ``R − 1 mm`` to a surface
  (:func:`~vsrc.sim.world3d.distance3`), and its time is measured. Solid ones
  (``walls="solid"``, as a study flies) hold the centre at ``R − 1 mm`` and slide it
  along (:func:`~vsrc.sim.contact3d.resolve3`); a contact is then a tick touching one.
- **Log and metrics.** :meth:`Flight3D.log` (:data:`LOG3_COLUMNS`) and
  :meth:`Flight3D.metrics`: time, 3D path length, contact time, and the overshoot along
  the exit's normal (the 2D rule in space: after the path first crosses the exit's
  plane going out, how far beyond the last target's sphere it goes along the unit
  vector from the exit's centre to that target).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from vsrc.core.controller import BASELINE_METHODS, RateController
from vsrc.core.params import Params
from vsrc.core.status import Status
from vsrc.sim.contact3d import resolve3
from vsrc.sim.dynamics import DT, MAX_YAW_RATE3
from vsrc.sim.world3d import distance3, obstacle_points3

__all__ = [
    "BASELINE_RANGE", "LOG3_COLUMNS", "MAX_YAW_RATE3", "Flight3D", "Metrics3D", "Sticks",
    "world_stick",
]  # fmt: skip


VEHICLE_ACCEL = 35.0
"""The point mass's acceleration limit [m/s²] (the paper's, as in 2D)."""

BASELINE_RANGE = 8.0
"""The perfect map's radius [m] for a baseline's 3D form: its sensor's range (PX4's and
ArduPilot's ``sensor_max_distance``, the range of the 2D baselines' sensor; the others
read less). A law's map stops at the law's own reach (``obstacle_points3``), which is
shorter than what PX4's and ArduPilot's braking reads."""

CONTACT_TOLERANCE = 1e-3
"""A contact: the centre closer than ``R − CONTACT_TOLERANCE`` [m] to a surface."""

LOG3_COLUMNS = (
    "t", "x", "y", "z", "vx", "vy", "vz", "yaw", "stick_forward", "stick_right",
    "stick_climb", "stick_yaw", "cmd_x", "cmd_y", "cmd_z", "scale_x", "scale_y", "risk",
    "risk_x", "risk_y", "clearance", "target", "button", "status",
)  # fmt: skip
"""The columns of :meth:`Flight3D.log`: time [s] from the first command; position [m]
and velocity [m/s] (world frame, z up); heading [rad, from +x counter-clockwise]; the
four stick axes [-1, 1]; the law's command [m/s] and diagnostics; the clearance [m]
(distance to the nearest surface less R); the current target; the button; the status."""


_X = LOG3_COLUMNS.index("x")
_CLEARANCE = LOG3_COLUMNS.index("clearance")


class Sticks(NamedTuple):
    """Mode-2 sticks, each in [-1, 1]: right stick forward/right (body frame), left stick
    climb (up positive) and yaw (positive turns left, counter-clockwise seen from above)."""

    forward: float
    right: float
    climb: float = 0.0
    yaw: float = 0.0


def world_stick(sticks: Sticks, yaw: float) -> tuple[float, float, float]:
    """The law's stick in the world frame: the horizontal part limited to the unit disc
    (direction kept), rotated by the heading ``yaw`` [rad]; climb as it is (clipped)."""
    f = min(max(float(sticks.forward), -1.0), 1.0)
    r = min(max(float(sticks.right), -1.0), 1.0)
    n = math.hypot(f, r)
    if n > 1.0:
        f, r = f / n, r / n
    c, s = math.cos(yaw), math.sin(yaw)
    # forward = (cos ψ, sin ψ), right = (sin ψ, −cos ψ) in a z-up frame
    return (f * c + r * s, f * s - r * c, min(max(float(sticks.climb), -1.0), 1.0))


@dataclass(frozen=True)
class Metrics3D:
    """A 3D trial's metrics: ``t_trial`` [s], ``d_total`` [m] (3D path length),
    ``t_contact`` [s], ``d_overshoot`` [m], ``completed``, ``least_clearance`` [m]."""

    t_trial: float
    d_total: float
    t_contact: float
    d_overshoot: float
    completed: bool
    least_clearance: float


class Flight3D:
    """A 3D trial in progress (module notes).

    Parameters
    ----------
    world : World3D
    method : str
        A law (C, H, R1, R2, R3, or an ``-RL`` one).
    params : Params, optional
    sensor : Lidar3D or DepthCamera, optional
        Fly with this sensor (its ``period`` and ``scan``) instead of the perfect map; the
        controller's ``max_data_age`` is then three periods.
    rng : numpy.random.Generator, optional
        The sensor's noise.
    max_yaw_rate : float
        A full yaw stick's rate [rad/s].
    controller_options : dict, optional
        More keywords for the controller (``scale_rate``, ``shaper``, …).
    vehicle : str or a vehicle, optional
        The paper's point mass (default), or a 3D vehicle by its spec
        (:func:`~vsrc.sim.vehicles3d.make_vehicle3`: ``"lag[:tau=…]"``,
        ``"px4-like[:…]"``, ``"rotorpy:SET[:…]"``), or any object with
        ``reset(position, velocity)`` and ``step(command, dt) -> (position, velocity)``
        (and, for solid surfaces, ``correct(position, velocity)``: the surfaces moved it).
    walls : {"ghost", "solid"}
        Ghost surfaces (default) let the robot pass and count the contact time; solid
        ones stop its centre at ``R − 1 mm`` and slide it along
        (:func:`vsrc.sim.contact3d.resolve3`).
    """

    def __init__(self, world, method: str, params: Params | None = None, *, sensor=None,
                 rng: np.random.Generator | None = None, max_yaw_rate: float = MAX_YAW_RATE3,
                 controller_options: dict | None = None, vehicle=None,
                 walls: str = "ghost"):  # fmt: skip
        self.world = world
        self.method = method
        if walls not in ("ghost", "solid"):
            raise ValueError(f"walls must be 'ghost' or 'solid', got {walls!r}")
        self.walls = walls
        self.params = Params() if params is None else params
        self.sensor = sensor
        self.rng = np.random.default_rng() if rng is None else rng
        self.max_yaw_rate = float(max_yaw_rate)
        options = dict(controller_options or {})
        if sensor is not None:
            options.setdefault("max_data_age", 3.0 * float(sensor.period))
        self.controller = RateController(method, self.params, dims=3, **options)
        # the perfect map's radius: a law's own reach, a baseline's sensor range
        self._reach = BASELINE_RANGE if method in BASELINE_METHODS else None
        self.position = np.array(world.start, dtype=np.float64)
        self.velocity = np.zeros(3)
        if isinstance(vehicle, str):  # a spec: point-mass, lag, px4-like, rotorpy:SET[:…]
            from vsrc.sim.vehicles3d import make_vehicle3

            vehicle = make_vehicle3(vehicle)  # None: the paper's point mass, flown here
        elif vehicle is not None and not (hasattr(vehicle, "reset") and hasattr(vehicle, "step")):
            raise ValueError(
                "vehicle must be a 3D vehicle spec (point-mass, lag, px4-like, rotorpy:SET) or "
                f"an object with reset() and step(), got {vehicle!r}"
            )
        self.vehicle = vehicle
        if vehicle is not None:
            vehicle.reset(self.position.copy(), np.zeros(3))
        if walls == "solid" and vehicle is not None and not hasattr(vehicle, "correct"):
            raise ValueError(
                f"walls='solid' needs a vehicle with correct(position, velocity); "
                f"{type(vehicle).__name__} has none"
            )
        self.yaw = 0.0
        self.override = False  # the operator's override: the law's risk scaling bypassed
        self.k = 0
        self.k0: int | None = None
        self.target = 0
        self.started = False
        self.completed = False
        self.status = Status.OK
        self.detail = ""
        self.command = np.zeros(3)
        self.last = None  # the last tick's Command
        self.clearance = float(distance3(world, self.position[None])[0]) - self.params.robot_radius
        self._was_down = False
        self._next_scan = 0.0
        self._rows: list[tuple] = []

    def tick(self, sticks: Sticks, button: bool = False) -> None:
        """Advance one tick (``DT``) with these sticks and button."""
        if self.completed:
            raise RuntimeError("the trial has ended; start a new Flight3D")
        sticks = Sticks(*sticks)
        self.yaw = (self.yaw + min(max(float(sticks.yaw), -1.0), 1.0) * self.max_yaw_rate * DT
                    + math.pi) % (2.0 * math.pi) - math.pi  # fmt: skip
        self._tick(world_stick(sticks, self.yaw), sticks, button)

    def tick_world(self, stick, button: bool = False) -> None:
        """Advance one tick with the law's stick given in the world frame (3 numbers,
        each clipped to [-1, 1] by the law; no heading, no disc): for attack programs
        and scripted pilots. The log's stick columns hold it as (x, y, z, 0)."""
        if self.completed:
            raise RuntimeError("the trial has ended; start a new Flight3D")
        s = tuple(float(c) for c in stick)
        self._tick(s, Sticks(*s, 0.0), button)

    def _tick(self, stick, sticks: Sticks, button: bool) -> None:
        k = self.k
        self.k += 1
        t = k * DT
        if not self.started:
            if stick == (0.0, 0.0, 0.0):
                self._was_down = bool(button)
                return
            self.started = True
            self.k0 = k
        p, v = self.position, self.velocity
        scan, scan_time = None, None
        if self.sensor is None:
            scan = obstacle_points3(self.world, p, v, params=self.params, reach=self._reach)
        elif t + 1e-9 >= self._next_scan:
            scan = self.sensor.scan(p, self.rng, yaw=self.yaw, t=t).points
            scan_time = t
            self._next_scan = t + float(self.sensor.period)
        cmd = self.controller.step(stick, tuple(p), tuple(v), scan, t=t, scan_time=scan_time,
                                   override=bool(self.override))  # fmt: skip
        self.last, self.status, self.detail = cmd, cmd.status, cmd.detail
        self.command = np.asarray(cmd.velocity, dtype=np.float64)
        self._rows.append((
            (k - self.k0) * DT, *p.tolist(), *v.tolist(), self.yaw, *map(float, sticks),
            *self.command.tolist(), cmd.scale_x, cmd.scale_y, cmd.risk, cmd.risk_x, cmd.risk_y,
            self.clearance, self.target, bool(button), str(cmd.status),
        ))  # fmt: skip
        if button and not self._was_down:
            target = self.world.targets[self.target]
            if float(np.linalg.norm(p - target.center)) <= target.radius:
                self.target += 1
                if self.target == len(self.world.targets):
                    self.completed = True
                    return
        self._was_down = bool(button)
        if self.vehicle is not None:
            position, velocity = self.vehicle.step(self.command, DT)
            self.position = np.array(position, dtype=np.float64)
            self.velocity = np.array(velocity, dtype=np.float64)
        else:
            dv = self.command - v
            n = float(np.linalg.norm(dv))
            if n > VEHICLE_ACCEL * DT:
                dv *= VEHICLE_ACCEL * DT / n
            self.velocity = v + dv
            self.position = p + self.velocity * DT
        if self.walls == "solid":
            r_s = self.params.robot_radius - CONTACT_TOLERANCE
            position, velocity, touched = resolve3(self.world.geometry, self.position,
                                                   self.velocity, r_s)  # fmt: skip
            if touched:
                self.position, self.velocity = position, velocity
                if self.vehicle is not None:
                    self.vehicle.correct(position.copy(), velocity.copy())
        self.clearance = (float(distance3(self.world, self.position[None])[0])
                          - self.params.robot_radius)  # fmt: skip

    def log(self):
        """The ticks so far as a pandas DataFrame (:data:`LOG3_COLUMNS`)."""
        import pandas as pd

        return pd.DataFrame(self._rows, columns=list(LOG3_COLUMNS))

    def metrics(self) -> Metrics3D:
        """This trial's metrics so far, by the 2D rules (:func:`vsrc.sim.metrics.trial_metrics`)
        on the log's rows: ``t_trial`` the last row's ``t``, ``d_total`` the path through
        the rows, ``t_contact`` ``dt`` times the rows in contact, ``d_overshoot``
        :func:`overshoot3` of the rows; ``least_clearance`` over the rows and the state
        now. Before the first command: zeros."""
        if not self._rows:
            return Metrics3D(0.0, 0.0, 0.0, 0.0, self.completed, self.clearance)
        rows = np.array([r[_X : _X + 3] for r in self._rows])
        clear = np.array([r[_CLEARANCE] for r in self._rows])
        steps = np.linalg.norm(np.diff(rows, axis=0), axis=1)
        if self.walls == "solid":  # touching: held at R − 1 mm (to rounding)
            contact = float(np.sum(clear <= -CONTACT_TOLERANCE + 1e-9)) * DT
        else:
            contact = float(np.sum(clear < -CONTACT_TOLERANCE)) * DT
        return Metrics3D(self._rows[-1][0], float(steps.sum()), contact,
                         overshoot3(rows, self.world), self.completed,
                         min(float(clear.min()), self.clearance))  # fmt: skip


def overshoot3(positions: np.ndarray, world) -> float:
    """``d_overshoot`` [m] of a 3D path (K, 3): after the first move that crosses the
    exit's plane going out (from behind it to beyond it, :attr:`World3D.exit_normal`),
    ``max(0, max (p − g)·ê − r)`` with ``g``, ``r`` the last target's centre and radius
    and ``ê`` the unit vector from the exit rectangle's centre to ``g``; 0 if the path
    never exits."""
    p = np.asarray(positions, dtype=float).reshape(-1, 3)
    if len(p) < 2:
        return 0.0
    a, b, c = (np.asarray(q, dtype=float) for q in world.exit)
    normal = world.exit_normal
    side = (p - b) @ normal
    crossed = (side[:-1] <= 0.0) & (side[1:] > 0.0)
    if not crossed.any():
        return 0.0
    k_exit = int(np.argmax(crossed))
    g = np.asarray(world.targets[-1].center, dtype=float)
    r = float(world.targets[-1].radius)
    centre = (a + c) / 2.0
    e_hat = g - centre
    e_hat = e_hat / np.linalg.norm(e_hat)
    beyond = (p[k_exit:] - g) @ e_hat - r
    return float(max(0.0, beyond.max()))
