"""A synthetic human operator: flies the route through the targets as a subject would.

The model, its parameters and the human-factors sources behind every default are
described in ``docs/pilot.md``; this docstring is the short version.

Each 10 ms tick :meth:`SyntheticPilot.act`

1. **perceives** the state seen ``delay`` seconds ago (a ring buffer of
   observations), with slowly varying perceptual noise on position (``position_noise``)
   and on velocity (Weber fraction ``speed_weber``), and extrapolates the seen position
   forward over the delay with the seen velocity (a constant-velocity forward model);
2. **guides**: projects the believed position on the current leg of the route
   (start → target 1 → … as a polyline) and asks for a desired velocity ``v_des``
   toward the route point ``speed·look_time`` ahead (pure pursuit), at the speed of a
   precomputed profile — the cruise speed, capped by the clearance to the walls
   (``clearance / steer_time``, the steering law), slowed before corners and braking
   at ``brake_decel`` to stop at the target — and slower still when off the route
   near walls; within 0.5 m of the target it homes straight in at
   ``distance / homing_time`` (a first-order approach, which gives Fitts' law);
3. **commands** through an internal model that expects the constant scale
   ``expected_scale`` (the paper's ``S_c`` = 5 m/s per unit stick):
   ``stick = g · v_des / expected_scale``. The gain ``g`` starts at 1 and adapts at
   rate ``correction_gain`` to the velocity error it perceives: the model's predicted
   response to the feed-forward ``v_des / expected_scale`` against the velocity seen
   (both ``delay`` old). Under C they agree and ``g`` stays near 1; when a method slows
   the robot, ``g`` grows and the pilot pushes harder (up to the stick's stop), and
   when the scale jumps back (the hallway exit) the robot surges until the pilot sees
   it and eases off;
4. **moves the hand**: the intended stick saturates at ``|axis| = 1`` (direction kept),
   gets signal-dependent motor noise (standard deviation ``motor_noise·|stick| +
   tremor``), passes a first-order neuromuscular lag ``lag``, and drifts slowly
   (``drift·|stick|``); the output is clipped to [−1, 1];
5. **presses** when it believes it is within ``press_fraction`` of the target radius
   and its seen speed is below ``press_speed``, holds the button ``press_duration``
   (±10 %), and moves on to the next target at once. If, ``delay`` + 0.15 s after the
   press, the target index it sees has not advanced, the press did not count: it goes
   back, aims closer to the centre (the press radius shrinks by 0.6) and tries again.
   When a firm push gets no motion for 0.5 s (a law holding the robot at a wall), it
   backs away from the nearest wall for 0.5 s and tries again.

It sees only the :class:`~vsrc.sim.trial.Observation` (time, position, velocity,
target index, world); it never sees the method, scale factors or risks, and imports
nothing from :mod:`vsrc.core`. All randomness comes from the generator given to
:meth:`SyntheticPilot.reset`. Worlds without a ``route`` get one from
:func:`vsrc.pilots.planning.plan_route`.

Examples
--------
>>> from vsrc.sim.trial import run_trial
>>> trial = run_trial("hallway-1", "C", SyntheticPilot(), seed=1, max_time=180)
>>> trial.completed
True
>>> SyntheticPilot.from_options(delay="0.3").params.delay
0.3
"""

from __future__ import annotations

import math

import numpy as np

from vsrc.pilots.params import PilotParams, params_from_options
from vsrc.pilots.planning import plan_route
from vsrc.pilots.population import draw_population
from vsrc.sim.dynamics import DT, ROBOT_RADIUS  # the robot disk as drawn on the screen
from vsrc.sim.geometry import distance_to_segments, segments
from vsrc.sim.trial import Observation
from vsrc.sim.world import World

__all__ = ["ROBOT_RADIUS", "PilotParams", "SyntheticPilot"]

_DS = 0.05  # sampling of the speed profile along a leg [m]
_INV_DS = 1.0 / _DS
_LOOP_MARGIN = 1.25  # least ratio of a position-loop time constant to the delay [1]
_HOME_RADIUS = 0.5  # distance from the target centre where homing takes over [m]
_PERCEPT_TAU = 0.1  # correlation time of the perceptual noise [s]
_DRIFT_TAU = 1.0  # correlation time of the hand's drift [s]
_SPEED_NOISE_FLOOR = 0.02  # perceptual speed noise at rest [m/s]
_CREEP = 0.2  # least speed the pilot asks for along the route [m/s]
_PREVIEW = 1.0  # how far ahead along the route the pilot judges the clearance [m]
_LOOK_MIN = 0.3  # shortest look-ahead distance of the pursuit [m]
_RETURN_MAX = 1.0  # largest speed of a return to the route [m/s]
_STUCK_PUSH = 0.5  # speed the pilot's push should give, to count as firm [m/s]
_STUCK_SPEED = 0.1  # seen speed below which the robot is not answering [m/s]
_STALL_SPEED = 0.05  # seen speed of a robot that does not move at all [m/s]
_STALL_PUSH2 = 0.15**2  # (expected speed [m/s])² of a push that should move it
_STUCK_TIME = 0.5  # how long before the pilot notices and backs away [s]
_ESCAPE_SPEED = 1.0  # speed asked for while backing away [m/s]
_ESCAPE_TIME = 0.5  # how long it backs away [s]
_JUDGE_SPEED = 1.0  # expected speed above which the pilot judges the response [m/s]
_JUDGE_SPEED2 = _JUDGE_SPEED**2
_GAIN_MIN, _GAIN_MAX = 0.2, 10.0  # range of the push-harder gain [1]
_CHECK_AFTER = 0.15  # time after the delay at which the pilot judges a press [s]
_RETRY_SHRINK = 0.6  # factor on the press radius after a press that did not count [1]
_NOISE_BLOCK = 8 * 1024  # standard normals drawn from the generator at a time


class _Leg:
    """Precomputed geometry of one leg of the route: the polyline to one target."""

    __slots__ = ("ax", "ay", "ux", "uy", "length", "s0", "last", "speed", "clear", "end", "data")

    def __init__(self, path: np.ndarray, segs: np.ndarray, p: PilotParams) -> None:
        d = np.diff(path, axis=0)
        length = np.hypot(d[:, 0], d[:, 1])
        u = d / length[:, None]
        s0 = np.concatenate([[0.0], np.cumsum(length)])
        end = float(s0[-1])
        self.ax, self.ay = path[:-1, 0].tolist(), path[:-1, 1].tolist()
        self.ux, self.uy = u[:, 0].tolist(), u[:, 1].tolist()
        self.length, self.s0 = length.tolist(), s0[:-1].tolist()
        self.last = len(length) - 1
        self.end = end
        # Samples every _DS along the leg, the last at its end.
        s = np.minimum(_DS * np.arange(int(math.ceil(end / _DS)) + 1), end)
        k = np.clip(np.searchsorted(s0, s, side="right") - 1, 0, self.last)
        pts = path[k] + u[k] * (s - s0[k])[:, None]
        clear = distance_to_segments(pts, segs) - ROBOT_RADIUS
        cap = np.minimum(p.cruise_speed, np.maximum(clear, 0.0) / p.steer_time)
        cap = np.maximum(cap, _CREEP)
        for i in range(1, len(length)):  # corners: slow by ((1 + cos θ)/2)²
            j = min(int(round(s0[i] / _DS)), len(s) - 1)
            cos_turn = float(u[i - 1] @ u[i])
            cap[j] = min(cap[j], max(_CREEP, cap[j] * (0.5 * (1.0 + cos_turn)) ** 2))
        homing = max(p.homing_time, _LOOP_MARGIN * p.delay)
        cap = np.minimum(cap, (end - s) / homing)  # the homing ramp: 0 at the target
        speed = cap.copy()
        for i in range(len(s) - 2, -1, -1):  # braking: backward pass at brake_decel
            reach = math.sqrt(speed[i + 1] ** 2 + 2.0 * p.brake_decel * (s[i + 1] - s[i]))
            speed[i] = min(speed[i], reach)
        self.speed = speed.tolist()
        # The least clearance over the next _PREVIEW metres: what the pilot sees coming.
        n_ahead = int(round(_PREVIEW / _DS))
        padded = np.concatenate([clear, np.full(n_ahead, clear[-1])])
        ahead = np.lib.stride_tricks.sliding_window_view(padded, n_ahead + 1).min(axis=1)
        self.clear = np.where(np.isfinite(ahead), ahead, 1e9).tolist()
        # Everything act() reads, as one tuple (one unpacking per tick).
        self.data = (self.ax, self.ay, self.ux, self.uy, self.length, self.s0, self.last,
                     self.speed, self.clear, self.end)  # fmt: skip


def _legs(world: World, p: PilotParams) -> list[_Leg]:
    """Split the world's route (or a planned one) into one leg per target."""
    route = world.route if world.route is not None else plan_route(world)
    route = np.asarray(route, dtype=float)
    if np.hypot(*(route[0] - world.start)) > 1e-6:
        route = np.vstack([world.start, route])
    segs = segments(world)
    legs = []
    start_seg, start_t = 0, 0.0  # where on the route the last leg ended
    current = route[:1]  # the leg being built, beginning where the last one ended
    for target in world.targets:
        c = target.center
        a, b = route[start_seg:-1], route[start_seg + 1 :]
        if len(a) == 0:  # the route has ended: straight to the target
            k, q, t_k = start_seg, route[-1], 1.0
        else:  # the route's point nearest the target, from where the last leg ended on
            ab = b - a
            t = np.sum((c - a) * ab, axis=1) / np.maximum(np.sum(ab * ab, axis=1), 1e-300)
            t = np.clip(t, 0.0, 1.0)
            t[0] = max(t[0], start_t)
            near = a + t[:, None] * ab
            i = int(np.argmin(np.hypot(*(near - c).T)))
            k, q, t_k = start_seg + i, near[i], float(t[i])
        path = np.vstack([current, route[start_seg + 1 : k + 1], q[None, :], c[None, :]])
        keep = np.ones(len(path), dtype=bool)
        keep[1:] = np.hypot(*(np.diff(path, axis=0).T)) > 1e-6
        path = path[keep]
        if len(path) < 2:  # the target is where the leg starts
            path = np.vstack([path, path + [1e-3, 0.0]])
        legs.append(_Leg(path, segs, p))
        current = np.vstack([c[None, :], q[None, :]]) if np.hypot(*(q - c)) > 1e-6 else c[None, :]
        start_seg, start_t = k, t_k
    return legs


class SyntheticPilot:
    """A model of a human operator flying the targets in order (see the module docstring).

    Parameters
    ----------
    params : PilotParams, optional
        The operator; the defaults when omitted.

    Notes
    -----
    ``act`` uses plain floats and :mod:`math` only, a fixed ring buffer for the delay
    and route geometry precomputed in :meth:`reset` (reused while the world object is
    the same); it costs about 9 µs on the 2-core build machine (``docs/pilot.md``).
    """

    def __init__(self, params: PilotParams | None = None) -> None:
        self.params = PilotParams() if params is None else params
        if not isinstance(self.params, PilotParams):
            raise ValueError(f"params must be a PilotParams, got {type(self.params).__name__}")
        self._world: World | None = None
        self._leg_caches: dict[int, tuple[World, list[_Leg]]] = {}  # per world: its legs
        self._rng: np.random.Generator | None = None

    def __repr__(self) -> str:
        return f"SyntheticPilot({self.params!r})"

    @classmethod
    def from_options(cls, **options: str) -> SyntheticPilot:
        """Build a pilot from command-line strings (``synthetic:seed=3,delay=0.3``).

        Parameters
        ----------
        **options : str
            Any :class:`PilotParams` field as ``name=value`` (a number, in the
            field's unit), and ``seed``: an integer ``≥ 0`` that picks one individual
            of the population, ``draw_population(1, numpy.random.default_rng(seed))[0]``,
            so the same seed always names the same simulated subject. Fields given
            explicitly override the individual's. Without ``seed`` the pilot has the
            default (median) parameters. ``seed`` does not seed the pilot's noise:
            that comes from the trial's generator (``run_trial(..., seed=)``).

        Raises
        ------
        ValueError
            For an unknown key or a value that is not a number in range; the message
            names the key and the value.

        Examples
        --------
        >>> SyntheticPilot.from_options(delay="0.3", cruise_speed="3").params.cruise_speed
        3.0
        >>> SyntheticPilot.from_options(speed="3")  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        ValueError: synthetic pilot: unknown option 'speed'='3'; known: seed, delay, ...
        """
        options = dict(options)
        base = PilotParams()
        if "seed" in options:
            text = options.pop("seed")
            try:
                seed = int(str(text).strip())
            except ValueError:
                seed = -1
            if seed < 0:
                raise ValueError(f"synthetic pilot: option seed={text!r} must be an integer >= 0")
            base = draw_population(1, np.random.default_rng(seed))[0]
        try:
            params = params_from_options(base, options, extra_keys=("seed",))
        except ValueError as e:
            raise ValueError(f"synthetic pilot: {e}") from None
        return cls(params)

    # --- the Pilot protocol ------------------------------------------------------------------

    def reset(self, world: World, rng: np.random.Generator | None) -> None:
        """Prepare for a trial in ``world``; all randomness will come from ``rng``.

        Parameters
        ----------
        world : World
            The map. Its route is split into one leg per target (or planned with
            :func:`~vsrc.pilots.planning.plan_route` when it has none).
        rng : numpy.random.Generator
            The trial's generator; ``None`` makes an unseeded one.
        """
        p = self.params
        cached = self._leg_caches.get(id(world))
        if cached is None or cached[0] is not world:  # (the world is kept: ids stay unique)
            cached = self._leg_caches[id(world)] = (world, _legs(world, p))
        self._world = world
        self._legs = [leg.data for leg in cached[1]]
        self._walls = [
            (ax, ay, bx - ax, by - ay, max((bx - ax) ** 2 + (by - ay) ** 2, 1e-300))
            for ax, ay, bx, by in segments(world).tolist()
        ]
        self._centers = [(float(t.center[0]), float(t.center[1])) for t in world.targets]
        self._radii = [float(t.radius) for t in world.targets]
        self._rng = np.random.default_rng() if rng is None else rng
        self._z: list[float] = []
        self._zi = 0
        n = int(round(p.delay / DT))
        self._n_delay = n
        self._ring: list[tuple] = [()] * (n + 1)
        self._k = 0
        rho = math.exp(-DT / _PERCEPT_TAU)
        self._rho = rho
        self._rho_c = math.sqrt(1.0 - rho * rho)
        rho = math.exp(-DT / _DRIFT_TAU)
        self._drift_rho = rho
        self._drift_c = p.drift * math.sqrt(1.0 - rho * rho)
        self._alpha = 1.0 if p.lag <= DT else DT / p.lag  # lag ≤ one tick: none
        a = self._alpha
        # Per-tick input noise scale that gives the wanted std after the lag filter.
        self._kappa = math.sqrt((2.0 - a) / a)
        self._n_targets = len(self._centers)
        self._const = (
            n + 1, self._rho, self._rho_c, p.position_noise, p.speed_weber, p.delay,
            max(p.homing_time, _LOOP_MARGIN * p.delay), math.sqrt(2.0 * p.brake_decel),
            p.cruise_speed, p.steer_time, max(p.look_time, _LOOP_MARGIN * p.delay),
            p.press_speed, p.press_duration, 1.0 / p.expected_scale, p.expected_scale,
            p.correction_gain * DT, DT / p.correction_memory, a, self._kappa, p.motor_noise,
            p.tremor, self._drift_rho, self._drift_c, p.expected_accel * DT,
        )  # fmt: skip
        # State.
        self._j = 0  # the target the pilot is going for
        self._seg = 0  # segment of the current leg
        self._frac = [p.press_fraction] * len(self._centers)
        self._npx = self._npy = self._nvx = self._nvy = 0.0  # perceptual noise (OU)
        self._drift_x = self._drift_y = 0.0  # the hand's slow drift (OU) [stick units]
        self._gain = 1.0  # how much harder than the internal model says the pilot pushes
        self._saturated = False
        self._hx = self._hy = 0.0  # hand (stick) position
        self._fx = self._fy = 0.0  # internal model: lagged feed-forward stick
        self._mvx = self._mvy = 0.0  # internal model: expected robot velocity [m/s]
        self._mpx = self._mpy = 0.0  # internal model: its integral, the expected path [m]
        self._button = False
        self._release_t = 0.0
        self._check_t = -1.0  # time to judge the last press; < 0: none pending
        self._check_j = 0
        self._next_press_t = 0.0
        self._stuck_t = 0.0  # how long the robot has not answered a firm push [s]
        self._escape_t = -1.0  # end of the current escape from a wall [s]; < 0: none
        self._escape_x = self._escape_y = 0.0

    def _start_escape(self, t: float, ex: float, ey: float) -> None:
        """Begin backing away from the wall nearest the believed position (ex, ey) [m]."""
        best, bx, by = math.inf, 0.0, 0.0
        for ax, ay, dx, dy, dd in self._walls:
            f = ((ex - ax) * dx + (ey - ay) * dy) / dd
            f = 0.0 if f < 0.0 else 1.0 if f > 1.0 else f
            wx = ex - ax - f * dx
            wy = ey - ay - f * dy
            d2 = wx * wx + wy * wy
            if d2 < best:
                best, bx, by = d2, wx, wy
        n = math.sqrt(best)
        if not (n > 1e-12 and math.isfinite(n)):
            return
        self._escape_x, self._escape_y = bx / n, by / n
        self._escape_t = t + _ESCAPE_TIME
        self._stuck_t = 0.0
        self._gain = 1.0

    def _normals(self) -> list[float]:
        self._z = self._rng.standard_normal(_NOISE_BLOCK).tolist()
        self._zi = 0
        return self._z

    def act(self, obs: Observation) -> tuple[tuple[float, float], bool]:
        """Return this tick's stick (each axis in [−1, 1]) and button, from ``obs``.

        Reads only ``obs.t``, ``obs.position``, ``obs.velocity`` and ``obs.target``
        (the world was read in :meth:`reset`).
        """
        (m, rho, rc, pos_noise, weber, delay, homing_time, sqrt2b, cruise, steer_time,
         look_time, press_speed, press_duration, inv_s, scale, gain_dt, leak, alpha, kappa,
         motor_noise, tremor, drift_rho, drift_c, dv_max) = self._const  # fmt: skip
        t = obs.t
        px, py = obs.position
        vx, vy = obs.velocity
        # 1. Perception: what was seen `delay` ago, with noise, extrapolated over the delay.
        ring = self._ring
        k = self._k
        if k == 0:
            for i in range(m):
                ring[i] = (px, py, vx, vy, obs.target, 0.0, 0.0, 0.0, 0.0)
        mvx, mvy, mpx, mpy = self._mvx, self._mvy, self._mpx, self._mpy
        ring[k % m] = (px, py, vx, vy, obs.target, mvx, mvy, mpx, mpy)
        dpx, dpy, dvx, dvy, seen_target, mvx_old, mvy_old, mpx_old, mpy_old = ring[(k + 1) % m]
        self._k = k + 1
        z, zi = self._z, self._zi
        if zi + 9 > len(z):
            z, zi = self._normals(), 0
        self._zi = zi + 8
        npx = self._npx = rho * self._npx + rc * z[zi]
        npy = self._npy = rho * self._npy + rc * z[zi + 1]
        nvx = self._nvx = rho * self._nvx + rc * z[zi + 2]
        nvy = self._nvy = rho * self._nvy + rc * z[zi + 3]
        sv = _SPEED_NOISE_FLOOR + weber * math.sqrt(dvx * dvx + dvy * dvy)
        svx = dvx + sv * nvx
        svy = dvy + sv * nvy
        # Where it is now: the seen position, moved on at the seen velocity, plus the
        # change of course its own commands have asked for since (efference copy).
        ex = dpx + pos_noise * npx + mpx - mpx_old + (svx - mvx_old) * delay
        ey = dpy + pos_noise * npy + mpy - mpy_old + (svy - mvy_old) * delay
        seen_speed = math.sqrt(svx * svx + svy * svy)
        # Stopped, as far as it can tell: seen so, and its commands since have not changed it.
        wvx = svx + mvx - mvx_old
        wvy = svy + mvy - mvy_old
        still = seen_speed < press_speed and wvx * wvx + wvy * wvy < press_speed * press_speed

        # 2. Which target: judge the last press once its result can have been seen.
        j = self._j
        check_t = self._check_t
        if check_t >= 0.0 and t >= check_t:
            check_t = self._check_t = -1.0
            if seen_target <= self._check_j:  # it did not count: back, aim closer
                j = self._check_j
                self._frac[j] *= _RETRY_SHRINK
                self._seg = self._legs[j][6]
        if check_t < 0.0 and seen_target > j:
            j, self._seg = seen_target, 0
        if j >= self._n_targets:
            j = self._n_targets - 1
        cx, cy = self._centers[j]
        tx = cx - ex
        ty = cy - ey
        dist = math.sqrt(tx * tx + ty * ty)

        # 3. Guidance: desired velocity along the leg (pure pursuit), or homing.
        ax, ay, uxs, uys, length, s0, last, speeds, clears, end = self._legs[j]
        i = self._seg
        wx = ex - ax[i]
        wy = ey - ay[i]
        ux = uxs[i]
        uy = uys[i]
        along = wx * ux + wy * uy
        if along > length[i] and i < last:
            while along > length[i] and i < last:
                i += 1
                wx = ex - ax[i]
                wy = ey - ay[i]
                ux = uxs[i]
                uy = uys[i]
                along = wx * ux + wy * uy
        elif along < 0.0 and i > 0:
            i -= 1
            wx = ex - ax[i]
            wy = ey - ay[i]
            ux = uxs[i]
            uy = uys[i]
            along = wx * ux + wy * uy
        self._seg = i
        s = s0[i] + (0.0 if along < 0.0 else length[i] if along > length[i] else along)
        homing = dist < _HOME_RADIUS or s >= end - 1e-9
        if homing:
            speed = dist / homing_time
            cap = sqrt2b * math.sqrt(dist)
            if cap < speed:
                speed = cap
            if cruise < speed:
                speed = cruise
            if dist > 1e-9:
                vdx = speed * tx / dist
                vdy = speed * ty / dist
            else:
                vdx = vdy = 0.0
        else:
            idx = int(s * _INV_DS)
            lateral = ux * wy - uy * wx  # signed distance left of the route [m]
            off = -lateral if lateral < 0.0 else lateral
            speed = (clears[idx] - off) / steer_time  # the room left, by the steering law
            if speed < _CREEP:
                speed = _CREEP
            if speeds[idx] < speed:
                speed = speeds[idx]
            look = speed * look_time
            if look < _LOOK_MIN:
                look = _LOOK_MIN
            back = off / look_time  # off the route, it heads back at least this fast
            if back > _RETURN_MAX:
                back = _RETURN_MAX
            if back > speed:
                speed = back
            sc = s + look
            if sc >= end:
                qx = cx - ex
                qy = cy - ey
            else:
                n = i
                while n < last and s0[n] + length[n] < sc:
                    n += 1
                r = sc - s0[n]
                qx = ax[n] + uxs[n] * r - ex
                qy = ay[n] + uys[n] * r - ey
            q = math.sqrt(qx * qx + qy * qy)
            if q > 1e-9:
                vdx = speed * qx / q
                vdy = speed * qy / q
            else:
                vdx = vdy = 0.0
        if self._escape_t >= 0.0:  # backing away from a wall that holds the robot
            if t < self._escape_t:
                vdx = _ESCAPE_SPEED * self._escape_x
                vdy = _ESCAPE_SPEED * self._escape_y
            else:
                self._escape_t = -1.0

        # 4. The button: press when believed inside and stopped; hold; then move on.
        button = self._button
        if button:
            if t >= self._release_t:
                button = self._button = False
        elif (
            check_t < 0.0
            and t >= self._next_press_t
            and dist <= self._frac[j] * self._radii[j]
            and still
        ):
            button = self._button = True
            jitter = z[zi + 8]
            jitter = -2.0 if jitter < -2.0 else 2.0 if jitter > 2.0 else jitter
            self._zi = zi + 9
            self._release_t = t + press_duration * (1.0 + 0.1 * jitter)
            self._check_t = self._next_press_t = t + delay + _CHECK_AFTER
            self._check_j = j
            if j + 1 < self._n_targets:
                j += 1
                self._seg = 0
        self._j = j

        # 5. Internal model: stick = gain · v_des / expected_scale. The gain grows when the
        # robot is seen slower than the model expected for the feed-forward, shrinks when
        # it is seen faster, and relaxes to 1 when there is nothing to judge.
        gain = self._gain
        expected2 = mvx_old * mvx_old + mvy_old * mvy_old
        if expected2 > _JUDGE_SPEED2:
            deficit = 1.0 - (svx * mvx_old + svy * mvy_old) / expected2
            deficit = -2.0 if deficit < -2.0 else 1.0 if deficit > 1.0 else deficit
            if deficit < 0.0 or not self._saturated:  # at the stop, only ease off
                gain += gain_dt * deficit * gain
        gain += (1.0 - gain) * leak
        gain = _GAIN_MIN if gain < _GAIN_MIN else _GAIN_MAX if gain > _GAIN_MAX else gain
        self._gain = gain
        g = gain * inv_s
        ix = g * vdx
        iy = g * vdy
        big = -ix if ix < 0.0 else ix
        big_y = -iy if iy < 0.0 else iy
        if big_y > big:
            big = big_y
        saturated = self._saturated = big > 1.0
        # A firm push the robot does not answer: after a while, back away from the wall.
        # (Or, on the way, any push the robot does not answer at all.)
        if self._escape_t < 0.0 and (
            (big * scale > _STUCK_PUSH and seen_speed < _STUCK_SPEED)
            or (not homing and seen_speed < _STALL_SPEED and mvx * mvx + mvy * mvy > _STALL_PUSH2)
        ):
            self._stuck_t += DT
            if self._stuck_t >= _STUCK_TIME:
                self._start_escape(t, ex, ey)
        else:
            self._stuck_t = 0.0
        if saturated:
            ix /= big
            iy /= big
        # 6. The hand: signal-dependent noise, neuromuscular lag, slow drift, the gate.
        mag = math.sqrt(ix * ix + iy * iy)
        sd = (motor_noise * mag + tremor) * kappa
        hx = self._hx = self._hx + alpha * (ix + sd * z[zi + 4] - self._hx)
        hy = self._hy = self._hy + alpha * (iy + sd * z[zi + 5] - self._hy)
        drx = self._drift_x = drift_rho * self._drift_x + drift_c * z[zi + 6]
        dry = self._drift_y = drift_rho * self._drift_y + drift_c * z[zi + 7]
        hx += drx * mag
        hy += dry * mag
        sx = 1.0 if hx > 1.0 else -1.0 if hx < -1.0 else hx
        sy = 1.0 if hy > 1.0 else -1.0 if hy < -1.0 else hy
        # The internal model's prediction of the robot's response to the feed-forward.
        fx = vdx * inv_s
        fy = vdy * inv_s
        big = -fx if fx < 0.0 else fx
        big_y = -fy if fy < 0.0 else fy
        if big_y > big:
            big = big_y
        if big > 1.0:
            fx /= big
            fy /= big
        fx = self._fx = self._fx + alpha * (fx - self._fx)
        fy = self._fy = self._fy + alpha * (fy - self._fy)
        dmx = scale * fx - mvx
        dmy = scale * fy - mvy
        dm2 = dmx * dmx + dmy * dmy
        if dm2 > dv_max * dv_max:
            f = dv_max / math.sqrt(dm2)
            dmx *= f
            dmy *= f
        mvx += dmx
        mvy += dmy
        self._mvx = mvx
        self._mvy = mvy
        self._mpx = mpx + mvx * DT
        self._mpy = mpy + mvy * DT
        return (sx, sy), button
