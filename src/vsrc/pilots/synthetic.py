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
   it and eases off. With ``surprise_gain`` above 0 (the surprise push) it also
   compares where it believed the robot was a delay ago with where it now sees it
   was, and pushes ``1 + surprise_gain·L`` times harder, ``L`` [m] the largest recent
   shortfall beyond ``surprise_threshold`` standard deviations of its own noise,
   remembered over ``surprise_memory``: a robot braked unexpectedly is pushed harder,
   and surges when the scale recovers;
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

It sees only the :class:`~vsrc.pilots.base.Observation` (time, position, velocity,
target index, world); it never sees the method, scale factors or risks, and imports
nothing from :mod:`vsrc.core`. All randomness comes from the generator given to
:meth:`SyntheticPilot.reset`. Worlds without a ``route`` get one from
:func:`vsrc.pilots.planning.plan_route`.

Examples
--------
>>> from vsrc.engine import run_trial
>>> trial = run_trial("hallway-1", "C", SyntheticPilot(), seed=1, max_time=180)
>>> trial.completed
True
>>> SyntheticPilot.from_options(delay="0.3").params.delay
0.3
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import ndtri

from vsrc.pilots import _kernel as _k
from vsrc.pilots._kernel import CREEP, DS  # one owner of each model constant
from vsrc.pilots.base import Observation
from vsrc.pilots.compiled import SYNTHETIC, PilotArgs
from vsrc.pilots.params import PilotParams, params_from_options
from vsrc.pilots.planning import plan_route
from vsrc.pilots.population import draw_population
from vsrc.sim.dynamics import DT, ROBOT_RADIUS  # the robot disk as drawn on the screen
from vsrc.sim.geometry import distance_to_segments, segments
from vsrc.sim.world import World

__all__ = ["ROBOT_RADIUS", "PilotParams", "SyntheticPilot"]

_LOOP_MARGIN = 1.25  # least ratio of a position-loop time constant to the delay [1]
_PERCEPT_TAU = 0.1  # correlation time of the perceptual noise [s]
_DRIFT_TAU = 1.0  # correlation time of the hand's drift [s]
_PREVIEW = 1.0  # how far ahead along the route the pilot judges the clearance [m]


class _Leg:
    """Precomputed geometry of one leg of the route: the polyline to one target."""

    __slots__ = ("a", "u", "ax", "ay", "ux", "uy", "length", "s0", "last", "speed", "clear", "end")

    def __init__(self, path: np.ndarray, distance, p: PilotParams) -> None:
        d = np.diff(path, axis=0)
        length = _norms(d)
        u = d / length[:, None]
        s0 = np.concatenate([[0.0], np.cumsum(length)])
        end = float(s0[-1])
        self.a, self.u = path[:-1], u  # each segment's start and unit vector (D columns)
        self.ax, self.ay = path[:-1, 0].tolist(), path[:-1, 1].tolist()
        self.ux, self.uy = u[:, 0].tolist(), u[:, 1].tolist()
        self.length, self.s0 = length.tolist(), s0[:-1].tolist()
        self.last = len(length) - 1
        self.end = end
        # Samples every DS along the leg, the last at its end.
        s = np.minimum(DS * np.arange(int(math.ceil(end / DS)) + 1), end)
        k = np.clip(np.searchsorted(s0, s, side="right") - 1, 0, self.last)
        pts = path[k] + u[k] * (s - s0[k])[:, None]
        clear = distance(pts) - ROBOT_RADIUS + p.risk_acceptance
        cap = np.minimum(p.cruise_speed, np.maximum(clear, 0.0) / p.steer_time)
        cap = np.maximum(cap, CREEP)
        for i in range(1, len(length)):  # corners: slow by ((1 + cos θ)/2)²
            j = min(int(round(s0[i] / DS)), len(s) - 1)
            cos_turn = float(u[i - 1] @ u[i])
            cap[j] = min(cap[j], max(CREEP, cap[j] * (0.5 * (1.0 + cos_turn)) ** 2))
        homing = max(p.homing_time, _LOOP_MARGIN * p.delay)
        cap = np.minimum(cap, (end - s) / homing)  # the homing ramp: 0 at the target
        speed = cap.copy()
        for i in range(len(s) - 2, -1, -1):  # braking: backward pass at brake_decel
            reach = math.sqrt(speed[i + 1] ** 2 + 2.0 * p.brake_decel * (s[i + 1] - s[i]))
            speed[i] = min(speed[i], reach)
        self.speed = speed.tolist()
        # The least clearance over the next _PREVIEW metres: what the pilot sees coming.
        n_ahead = int(round(_PREVIEW / DS))
        padded = np.concatenate([clear, np.full(n_ahead, clear[-1])])
        ahead = np.lib.stride_tricks.sliding_window_view(padded, n_ahead + 1).min(axis=1)
        self.clear = np.where(np.isfinite(ahead), ahead, 1e9).tolist()


def _norms(d: np.ndarray) -> np.ndarray:
    """The length of each row of ``d`` (K, 2) or (K, 3): ``hypot`` in the plane, so a
    third component of 0 changes no bit."""
    n = np.hypot(d[:, 0], d[:, 1])
    return n if d.shape[1] == 2 else np.hypot(n, d[:, 2])


def _legs(world: World, p: PilotParams) -> list[_Leg]:
    """Split the world's route (or a planned one) into one leg per target."""
    route = world.route if world.route is not None else plan_route(world)
    segs = segments(world)
    return split_legs(np.asarray(route, dtype=float), world.start, world.targets,
                      lambda pts: distance_to_segments(pts, segs), p)  # fmt: skip


def split_legs(route: np.ndarray, start, targets, distance, p: PilotParams) -> list[_Leg]:
    """Split ``route`` (M, D) into one leg per target (``targets``' ``center`` and
    ``radius``), from ``start``; ``distance(points)`` is each point's distance to the
    nearest wall [m] (the speed profile's clearance). D is 2 or 3."""
    start = np.asarray(start, dtype=float)
    if _norms((route[0] - start)[None])[0] > 1e-6:
        route = np.vstack([start, route])
    legs = []
    start_seg, start_t = 0, 0.0  # where on the route the last leg ended
    current = route[:1]  # the leg being built, beginning where the last one ended
    for target in targets:
        c = np.asarray(target.center, dtype=float)
        a, b = route[start_seg:-1], route[start_seg + 1 :]
        if len(a) == 0:  # the route has ended: straight to the target
            k, q, t_k = start_seg, route[-1], 1.0
        else:  # the route's point nearest the target, from where the last leg ended on
            ab = b - a
            t = np.sum((c - a) * ab, axis=1) / np.maximum(np.sum(ab * ab, axis=1), 1e-300)
            t = np.clip(t, 0.0, 1.0)
            t[0] = max(t[0], start_t)
            near = a + t[:, None] * ab
            i = int(np.argmin(_norms(near - c)))
            k, q, t_k = start_seg + i, near[i], float(t[i])
        path = np.vstack([current, route[start_seg + 1 : k + 1], q[None, :], c[None, :]])
        keep = np.ones(len(path), dtype=bool)
        keep[1:] = _norms(np.diff(path, axis=0)) > 1e-6
        path = path[keep]
        if len(path) < 2:  # the target is where the leg starts
            path = np.vstack([path, path + 1e-3 * np.eye(path.shape[1])[0]])
        legs.append(_Leg(path, distance, p))
        far = _norms((q - c)[None])[0] > 1e-6
        current = np.vstack([c[None, :], q[None, :]]) if far else c[None, :]
        start_seg, start_t = k, t_k
    return legs


def trial_style(p: PilotParams, n: int, rng: np.random.Generator) -> float:
    """Trial ``n``'s speed factor (1 for the session's first): practice (the power law
    of practice) times the trial-to-trial variation (one normal from the trial's
    generator ``rng``, drawn only when ``trial_jitter > 0``)."""
    style = 1.0
    if p.practice > 0.0:
        style = 1.0 - p.practice * n ** (-p.practice_exponent)
    if p.trial_jitter > 0.0:
        z = float(rng.standard_normal())
        z = -2.0 if z < -2.0 else 2.0 if z > 2.0 else z
        style *= math.exp(p.trial_jitter * z)
    return style


def trial_floats(size: int, previous: np.ndarray | None, p: PilotParams) -> np.ndarray:
    """The kernel's float state (``PilotState.f``, ``size`` long) at a trial's start: the
    slow adaptive process as the last trial of the session left it (``previous``; None
    for the first), the push-harder gain at its resting value, nothing pending."""
    f = np.zeros(size)
    if previous is not None:  # the slow adaptive process, as the last trial left it
        f[_k.SLOW] = previous[_k.SLOW]
        f[_k.W0 : _k.N_F] = previous[_k.W0 : _k.N_F]
    # how much harder than the internal model says it pushes, at rest (deflection 0)
    slow = _k.slow_at(f, 0.0, p.slow_locality) if p.slow_locality > 0.0 else f[_k.SLOW]
    f[_k.GAIN] = 1.0 + slow
    f[_k.CHECK_T] = -1.0  # time to judge the last press; < 0: none pending
    f[_k.ESCAPE_T] = -1.0  # end of the current escape from a wall [s]; < 0: none
    return f


def pilot_constants(p: PilotParams, style: float) -> np.ndarray:
    """The kernel's per-trial constants (``PilotState.c``) of pilot ``p`` in a trial
    flown at speed factor ``style``."""
    n = int(round(p.delay / DT))
    rate = p.lapse_rate * DT  # chance of a lapse starting in a tick
    lapse_z = math.inf if rate <= 0.0 else float(ndtri(1.0 - min(rate, 0.5)))
    rho = math.exp(-DT / _PERCEPT_TAU)
    drift_rho = math.exp(-DT / _DRIFT_TAU)
    alpha = 1.0 if p.lag <= DT else DT / p.lag  # lag ≤ one tick: none
    kappa = math.sqrt((2.0 - alpha) / alpha)  # input noise giving the wanted sd after the lag
    return np.array([
        n + 1, rho, math.sqrt(1.0 - rho * rho), p.position_noise, p.speed_weber, p.delay,
        max(p.homing_time, _LOOP_MARGIN * p.delay), math.sqrt(2.0 * p.brake_decel),
        p.cruise_speed, p.steer_time, max(p.look_time, _LOOP_MARGIN * p.delay),
        p.press_speed, p.press_duration, 1.0 / p.expected_scale, p.expected_scale,
        p.correction_gain * DT, DT / p.correction_memory, alpha, kappa, p.motor_noise,
        p.tremor, drift_rho, p.drift * math.sqrt(1.0 - drift_rho * drift_rho),
        p.expected_accel * DT, style, p.windup, p.slow_gain * DT,
        DT / p.slow_memory, lapse_z, p.lapse_duration, 9 if lapse_z == math.inf else 10,
        p.lapse_guard, p.judge_accel, p.slow_locality, p.surprise_gain,
        DT / p.surprise_memory, p.surprise_threshold,
    ])  # fmt: skip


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
        self._leg_caches: dict[int, tuple[World, tuple]] = {}  # per world: its route arrays
        self.state: _k.PilotState | None = None  # the kernel's state, made by reset()
        self.trials_flown = 0  # trials of this session begun (practice; see new_session)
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
            cached = self._leg_caches[id(world)] = (world, _route_arrays(world, p))
        self._world = world
        lseg, lmeta, lend, lprof, walls, centers, radii = cached[1]
        self._rng = np.random.default_rng() if rng is None else rng
        n = int(round(p.delay / DT))
        const = pilot_constants(p, self._style())
        f = trial_floats(_k.N_F, None if self.state is None else self.state.f, p)
        self.trials_flown += 1
        self.state = _k.PilotState(
            f=f,
            i=np.zeros(_k.N_I, dtype=np.int64),
            c=const,
            ring=np.zeros((n + 1, 12)),
            frac=np.full(len(radii), p.press_fraction),
            z=np.zeros(_k.NOISE_BLOCK),
            lseg=lseg,
            lmeta=lmeta,
            lend=lend,
            lprof=lprof,
            walls=walls,
            centers=centers,
            radii=radii,
        )

    def _style(self) -> float:
        """This trial's speed factor (:func:`trial_style`): the next trial of the session."""
        return trial_style(self.params, self.trials_flown + 1, self._rng)

    def new_session(self) -> None:
        """Forget the past trials: the next is a novice's first (practice) and the slow
        adaptive process starts at zero. A new pilot starts a session by itself."""
        self.trials_flown = 0
        self.state = None

    def compiled(self) -> PilotArgs:
        """This pilot for the engine's compiled loop: its code and :attr:`state` (the
        state the Python :meth:`act` updates too; valid after :meth:`reset`)."""
        return PilotArgs(SYNTHETIC, self.state, _NO_STICKS, _NO_BUTTONS, _NO_ROW)

    @property
    def rng(self) -> np.random.Generator | None:
        """The generator of the current trial (from :meth:`reset`)."""
        return self._rng

    def act(self, obs: Observation) -> tuple[tuple[float, float], bool]:
        """Return this tick's stick (each axis in [−1, 1]) and button, from ``obs``.

        Reads only ``obs.t``, ``obs.position``, ``obs.velocity`` and ``obs.target``
        (the world was read in :meth:`reset`).
        """
        state = self.state
        if _k.needs_normals(state):  # the block the kernel is about to start (see _kernel)
            state.z[:] = self._rng.standard_normal(_k.NOISE_BLOCK)
        px, py = obs.position
        vx, vy = obs.velocity
        sx, sy, button = _k.act(obs.t, px, py, vx, vy, obs.target, state, None)
        return (sx, sy), button


_NO_STICKS = np.zeros((0, 2))
_NO_BUTTONS = np.zeros(0, dtype=np.bool_)
_NO_ROW = np.zeros(1, dtype=np.int64)


def _route_arrays(world: World, p: PilotParams) -> tuple[np.ndarray, ...]:
    """The legs, walls and targets of ``world`` in the kernel's array layout."""
    legs = _legs(world, p)
    lseg = np.array(
        [
            row
            for leg in legs
            for row in zip(leg.ax, leg.ay, leg.ux, leg.uy, leg.length, leg.s0, strict=True)
        ]  # fmt: skip
    ).reshape(-1, 6)
    nseg = [leg.last + 1 for leg in legs]
    nprof = [len(leg.speed) for leg in legs]
    lmeta = np.column_stack([np.cumsum([0, *nseg[:-1]]), nseg, np.cumsum([0, *nprof[:-1]])])
    lprof = np.array(
        [row for leg in legs for row in zip(leg.speed, leg.clear, strict=True)]
    ).reshape(-1, 2)
    walls = np.array(
        [
            (ax, ay, bx - ax, by - ay, max((bx - ax) ** 2 + (by - ay) ** 2, 1e-300))
            for ax, ay, bx, by in segments(world).tolist()
        ]
    ).reshape(-1, 5)
    centers = np.array([(float(t.center[0]), float(t.center[1])) for t in world.targets])
    radii = np.array([float(t.radius) for t in world.targets])
    lend = np.array([leg.end for leg in legs])
    return lseg, lmeta.astype(np.int64), lend, lprof, walls, centers.reshape(-1, 2), radii
