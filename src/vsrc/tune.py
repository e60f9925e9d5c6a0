"""``vsrc tune``: identify a vehicle from a flight log and find the filter's options that
keep R1–R3 off the walls on it (docs/vehicles.md, "Tuning from a flight log").

1. **Read** the log (:func:`read_flight_log`): the commanded and the flown horizontal
   velocity over time, from

   * a CSV or Parquet file with columns ``t, vx, vy, cmd_x, cmd_y`` (others ignored) —
     a vsrc trial log has them;
   * a ROS 2 bag (a rosbag2 directory, ``.mcap`` or ``.db3``; the ``[ros]`` extra):
     ``geometry_msgs/Twist`` commands (``/cmd_vel``, body frame) and
     ``nav_msgs/Odometry`` (``/odom``: the body-frame twist turned into the odom frame
     by the pose's yaw), the command held from one message to the next;
   * a PX4 ULog (``.ulg``; ``pyulog``, the ``[tune]`` extra): ``vehicle_local_position``
     (``vx, vy``) and the velocity set-point of ``trajectory_setpoint`` (else
     ``vehicle_local_position_setpoint``).

   Both signals are put on a 100 Hz grid (the flown velocity interpolated, the command
   held). Refused with one line: a missing column or topic, NaN or infinite values,
   time not increasing, a log under :data:`MIN_SECONDS`, or no excitation (the command
   never changes by :data:`MIN_STEP` within a second): a recommendation from too
   little data would be a guess.
2. **Fit** the ``lag`` vehicle (:mod:`vsrc.sim.lag`) to it (:func:`fit_lag`): the delay on
   a grid of whole ticks, the time constant, acceleration and jerk limits by least
   squares on the velocity the model flies under the logged command, from the logged
   initial velocity. The measure of fit: RMSE [m/s] and R² of the velocity. Also
   measured straight from the log: the largest acceleration and deceleration reached.
3. **Check** (:func:`recommend`): the shaper's ``accel`` at 90, 70 and 50 % of the
   braking the vehicle showed (the fitted ``a_max`` or the log's largest deceleration,
   the smaller); for each, ``latency`` from the vehicle's lag (delay + time constant +
   ``accel/j_max``) and then a ``margin`` are raised until R1–R3 touch no wall in any
   attack program flown on the fitted ``lag`` in the paper's four hallways; of the safe
   sets, the one with which R3 flies hallway-1's first leg fastest.
4. **Write** ``FILE.toml`` (``[params]`` and ``[controller]``, for ``--config`` and
   :meth:`~vsrc.RateController.from_config`), ``FILE.md`` (a one-page report) and
   ``FILE.png`` (the measured and fitted velocity).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit

from vsrc.files import write_atomic
from vsrc.sim.lag import LagParams, lag_reset, lag_step
from vsrc.sim.vehicle_options import VehicleOptions

__all__ = [
    "MIN_SECONDS",
    "MIN_STEP",
    "FlightLog",
    "LagFit",
    "TuneError",
    "fit_lag",
    "read_flight_log",
    "recommend",
    "tune",
]

DT = 0.01
MIN_SECONDS = 3.0
"""[s] the shortest log that is fitted."""
MIN_STEP = 0.5
"""[m/s] the command must change by this much within one second, at least once."""
_MAX_ROWS = 2_000_000  # 5.5 hours at 100 Hz


class TuneError(ValueError):
    """A flight log cannot be read or cannot support a fit (one line, naming the file)."""


@dataclass(frozen=True)
class FlightLog:
    """Command and flown velocity on a uniform grid of :data:`DT` (world frame)."""

    t: np.ndarray
    cmd: np.ndarray  # (N, 2) [m/s]
    v: np.ndarray  # (N, 2) [m/s]
    source: str


# -- reading ----------------------------------------------------------------------------


def read_flight_log(path, *, cmd_topic: str = "/cmd_vel", odom_topic: str = "/odom") -> FlightLog:
    """The log at ``path`` (module notes), on a 100 Hz grid; :class:`TuneError` naming
    the file and what is wrong."""
    path = Path(path)
    if not path.exists():
        raise TuneError(f"{path}: no such file or directory")
    suffix = path.suffix.lower()
    if suffix in (".csv", ".parquet"):
        t, v, cmd = _read_table(path)
    elif suffix == ".ulg":
        t, v, cmd = _read_ulog(path)
    elif path.is_dir() or suffix in (".mcap", ".db3"):
        t, v, cmd = _read_bag(path, cmd_topic, odom_topic)
    else:
        raise TuneError(
            f"{path}: not a flight log vsrc reads (.csv, .parquet, .ulg, or a ROS 2 bag: "
            "a directory, .mcap or .db3)"
        )
    return _on_grid(path, t, v, cmd)


def _read_table(path: Path):
    import pandas as pd

    try:
        frame = pd.read_parquet(path) if path.suffix.lower() == ".parquet" else pd.read_csv(path)
    except Exception as exc:  # a torn or foreign file: one line
        raise TuneError(f"{path}: cannot read it: {type(exc).__name__}: {exc}") from None
    need = ["t", "vx", "vy", "cmd_x", "cmd_y"]
    missing = [c for c in need if c not in frame.columns]
    if missing:
        raise TuneError(
            f"{path}: missing column(s) {', '.join(missing)}; a flight log needs {', '.join(need)}"
        )
    try:
        data = frame[need].to_numpy(dtype=np.float64)
    except (TypeError, ValueError):
        raise TuneError(f"{path}: columns {', '.join(need)} must be numbers") from None
    return data[:, 0], data[:, 1:3], data[:, 3:5]


def _read_ulog(path: Path):
    try:
        from pyulog import ULog
    except ImportError:
        raise TuneError(
            f"{path}: reading a PX4 ULog needs pyulog: pip install 'vsrc[tune]'"
        ) from None
    try:
        ulog = ULog(str(path), ["vehicle_local_position", "trajectory_setpoint",
                                "vehicle_local_position_setpoint"])  # fmt: skip
    except Exception as exc:
        raise TuneError(f"{path}: not a readable ULog: {type(exc).__name__}: {exc}") from None
    topics = {d.name: d.data for d in ulog.data_list}
    if "vehicle_local_position" not in topics:
        raise TuneError(f"{path}: no vehicle_local_position topic (the flown velocity)")
    setpoint = next(
        (n for n in ("trajectory_setpoint", "vehicle_local_position_setpoint") if n in topics),
        None,
    )
    if setpoint is None:
        raise TuneError(
            f"{path}: no trajectory_setpoint or vehicle_local_position_setpoint (the command)"
        )
    pos = topics["vehicle_local_position"]
    sp = topics[setpoint]
    keys = ("velocity[0]", "velocity[1]") if "velocity[0]" in sp else ("vx", "vy")
    if not all(k in sp for k in keys):
        raise TuneError(f"{path}: {setpoint} has no velocity set-point")
    t_v = pos["timestamp"] * 1e-6
    t_c = sp["timestamp"] * 1e-6
    v = np.column_stack([pos["vx"], pos["vy"]]).astype(np.float64)
    c = np.column_stack([sp[keys[0]], sp[keys[1]]]).astype(np.float64)
    return _merge(path, t_v, v, t_c, c)


def _read_bag(path: Path, cmd_topic: str, odom_topic: str):
    from vsrc.adapters.bag import BagError, _connection, _open_reader, typestore, yaw_of

    try:
        reader = _open_reader(path)
    except (BagError, ImportError) as exc:
        raise TuneError(str(exc)) from None
    store = typestore()
    try:
        odom = _connection(reader, odom_topic, "nav_msgs/msg/Odometry", "--odom-topic")
        cmd = _connection(reader, cmd_topic, "geometry_msgs/msg/Twist", "--cmd-topic")
        tv, vs, tc, cs = [], [], [], []
        yaw = 0.0
        for conn, stamp, raw in reader.messages(connections=[*odom, *cmd]):
            msg = store.deserialize_cdr(raw, conn.msgtype)
            t = stamp * 1e-9
            if conn.topic == odom_topic:
                yaw = yaw_of(msg.pose.pose.orientation)
                bx, by = msg.twist.twist.linear.x, msg.twist.twist.linear.y
                tv.append(t)
                vs.append((bx * math.cos(yaw) - by * math.sin(yaw),
                           bx * math.sin(yaw) + by * math.cos(yaw)))  # fmt: skip
            else:
                bx, by = msg.linear.x, msg.linear.y
                tc.append(t)
                cs.append((bx * math.cos(yaw) - by * math.sin(yaw),
                           bx * math.sin(yaw) + by * math.cos(yaw)))  # fmt: skip
    except BagError as exc:
        raise TuneError(str(exc)) from None
    except Exception as exc:
        raise TuneError(f"{path}: cannot read the bag: {type(exc).__name__}: {exc}") from None
    finally:
        reader.close()
    if not tv or not tc:
        raise TuneError(f"{path}: {odom_topic} or {cmd_topic} has no messages")
    return _merge(path, np.array(tv), np.array(vs), np.array(tc), np.array(cs))


def _merge(path, t_v, v, t_c, c):
    """The flown velocity's times, and the command held at them (none before the first)."""
    for name, t in (("velocity", t_v), ("command", t_c)):
        if len(t) < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise TuneError(f"{path}: the {name}'s time stamps must be finite and increasing")
    keep = t_v >= t_c[0]
    t_v, v = t_v[keep], v[keep]
    idx = np.searchsorted(t_c, t_v, side="right") - 1
    return t_v, v, c[idx]


def _on_grid(path, t, v, cmd) -> FlightLog:
    if len(t) > _MAX_ROWS:
        raise TuneError(f"{path}: {len(t)} rows; at most {_MAX_ROWS} are fitted")
    for name, a in (("t", t), ("velocity", v), ("command", cmd)):
        if not np.all(np.isfinite(a)):
            row = int(np.argwhere(~np.isfinite(np.atleast_2d(a.T).T))[0][0])
            raise TuneError(f"{path}: {name} is not finite at row {row}")
    if len(t) < 2 or np.any(np.diff(t) <= 0):
        raise TuneError(f"{path}: time t must increase from row to row")
    if t[-1] - t[0] < MIN_SECONDS:
        raise TuneError(
            f"{path}: {t[-1] - t[0]:.2f} s of flight; at least {MIN_SECONDS:g} s are needed"
        )
    grid = np.arange(t[0], t[-1], DT)
    vg = np.column_stack([np.interp(grid, t, v[:, 0]), np.interp(grid, t, v[:, 1])])
    # the command held at each grid time (a row's own time counts as reached: the grid's
    # rounding, ~1e-13 s, must not pair a state with the previous row's command)
    idx = np.clip(np.searchsorted(t, grid + 1e-7, side="right") - 1, 0, len(t) - 1)
    cg = cmd[idx]
    window = int(round(1.0 / DT))
    change = np.hypot(*(cg[window:] - cg[:-window]).T) if len(cg) > window else np.zeros(0)
    if change.size == 0 or change.max() < MIN_STEP:
        raise TuneError(
            f"{path}: no excitation: the command never changes by {MIN_STEP:g} m/s within "
            "a second (fly a few steps of the stick to fit the vehicle)"
        )
    return FlightLog(grid - grid[0], cg, vg, str(path))


# -- fitting ----------------------------------------------------------------------------


@njit(cache=True)
def _simulate(params, cmd, v0, dt):
    """The ``lag`` vehicle's velocity under ``cmd`` (N, 2) from steady flight at ``v0``."""
    capacity = 1 + int(math.ceil(params[1] / 0.001 - 1e-9))
    state = np.zeros(7 + 2 * capacity)
    lag_reset(params, state, 0.0, 0.0, v0[0], v0[1])
    n = cmd.shape[0]
    out = np.empty((n, 2))
    out[0, 0] = v0[0]
    out[0, 1] = v0[1]
    for k in range(n - 1):
        _px, _py, vx, vy = lag_step(params, state, cmd[k, 0], cmd[k, 1], dt)
        out[k + 1, 0] = vx
        out[k + 1, 1] = vy
    return out


@dataclass(frozen=True)
class LagFit:
    """A ``lag`` vehicle fitted to a flight log.

    Attributes
    ----------
    params : LagParams
    rmse : float
        Root-mean-square error of the fitted velocity [m/s].
    r2 : float
        Share of the velocity's variance the model explains.
    accel, decel : float
        The largest acceleration and deceleration along the velocity the log reached
        [m/s²] (from a 0.05 s smoothed velocity).
    seconds : float
        Length of the log [s].
    """

    params: LagParams
    rmse: float
    r2: float
    accel: float
    decel: float
    seconds: float


def fit_lag(log: FlightLog) -> LagFit:
    """Fit ``lag``'s delay, time constant, acceleration and jerk limits to ``log``."""
    from scipy.optimize import least_squares

    v, cmd = log.v, log.cmd
    v0 = v[0].copy()
    sst = float(np.sum((v - v.mean(axis=0)) ** 2))

    def residual(x, delay):
        tau, a_max, j_max = np.exp(x)
        model = _simulate(np.array([tau, delay, a_max, j_max]), cmd, v0, DT)
        return (model - v).ravel()

    best = None
    x0 = np.log([0.2, 10.0, 100.0])
    bounds = (np.log([DT, 0.2, 1.0]), np.log([5.0, 100.0, 10000.0]))
    for ticks in range(0, 51, 1):
        delay = ticks * DT
        r = least_squares(residual, x0, bounds=bounds, args=(delay,), x_scale=1.0,
                          max_nfev=60)  # fmt: skip
        cost = float(np.sum(r.fun**2))
        if best is None or cost < best[0]:
            best = (cost, r.x, delay)
        if best is not None and ticks > 5 and cost > 4 * best[0]:
            break  # well past the minimum
    cost, x, delay = best
    tau, a_max, j_max = (float(e) for e in np.exp(x))
    params = LagParams(tau=round(tau, 4), delay=round(delay, 4), a_max=round(a_max, 3),
                       j_max=round(j_max, 2))  # fmt: skip
    k = max(1, int(round(0.05 / DT)))
    smooth = np.column_stack([np.convolve(v[:, i], np.ones(k) / k, mode="same") for i in (0, 1)])
    acc = np.diff(smooth, axis=0) / DT
    speed = np.hypot(*smooth.T)
    along = np.sum(acc * smooth[1:], axis=1) / np.maximum(speed[1:], 1e-9)
    inner = slice(k, len(along) - k)
    return LagFit(
        params=params,
        rmse=math.sqrt(cost / v.size),
        r2=1.0 - cost / sst if sst > 0 else math.nan,
        accel=float(max(0.0, along[inner].max())),
        decel=float(max(0.0, -along[inner].min())),
        seconds=float(log.t[-1]),
    )


# -- checking ----------------------------------------------------------------------------


def attack(vehicle: str, options: VehicleOptions, worlds=None) -> dict:
    """R1–R3 under every attack program on ``vehicle`` with ``options`` (ghost walls):
    ``{"trials", "contacts", "least"}`` (least clearance [m])."""
    from vsrc.engine.trial import run_trial
    from vsrc.pilots.adversarial import adversarial_pilots, pilot_seconds
    from vsrc.sim.world import load_world

    worlds = worlds or ("hallway-1", "hallway-2", "hallway-3", "hallway-4")
    params = options.params()
    trials = contacts = 0
    least = math.inf
    for i, name in enumerate(worlds):
        world = load_world(name)
        for _, pilot in adversarial_pilots(seed=i):
            for method in ("R1", "R2", "R3"):
                trial = run_trial(world, method, pilot, params=params, vehicle=vehicle,
                                  controller_options=options.controller_options(),
                                  walls="ghost", max_time=pilot_seconds(pilot) + 1.0)  # fmt: skip
                c = float(np.min(trial.columns["clearance"]))
                trials += 1
                contacts += c < -0.001
                least = min(least, c)
    return {"trials": trials, "contacts": contacts, "least": least}


def leg_flight(vehicle: str, options: VehicleOptions):
    """R3 at full stick along hallway-1's first leg (the start, the entrance and the
    first corner lie on one line), ghost walls: the :class:`~vsrc.engine.trial.Trial`."""
    from vsrc.engine.trial import run_trial
    from vsrc.pilots.adversarial import straight

    return run_trial("hallway-1", "R3", straight(0.0, 12.0), params=options.params(),
                     controller_options=options.controller_options(), vehicle=vehicle,
                     walls="ghost", max_time=12.0)  # fmt: skip


def leg_speed(trial) -> float:
    """Flyability: the mean speed [m/s] of a :func:`leg_flight` from the leg's entrance,
    x = 8 m, to 0.7 m before the corner's centreline, x = 11.3 m (0 if it never gets
    there)."""
    x = np.asarray(trial.columns["x"])
    t = np.asarray(trial.columns["t"])
    i0, i1 = int(np.argmax(x >= 8.0)), int(np.argmax(x >= 11.3))
    return float((x[i1] - x[i0]) / (t[i1] - t[i0])) if i1 > i0 else 0.0


SHARES = (0.9, 0.7, 0.5)
"""The shaper's ``accel`` tried, as shares of the braking the vehicle showed."""


def recommend(fit: LagFit, worlds=None, log=None) -> tuple[VehicleOptions, dict, list]:
    """The options for the fitted vehicle (module notes, step 3): for each shaper
    ``accel`` (:data:`SHARES` of the braking it showed), the smallest ``latency`` (from
    the vehicle's lag ``τ + delay + accel/j_max``, × 1, 1.25, 1.5, 2, plus two ticks),
    then ``margin`` 0.05 m, under which no attack program touches a wall; of those, the
    one with the fastest flight along hallway-1's first leg. Returns it, its attack
    result and every candidate tried ``(options, result, leg speed or None)``."""
    from vsrc.core.shaper import Shaper
    from vsrc.sim.plants import Lag, vehicle_spec

    p = fit.params
    vehicle = vehicle_spec(Lag(p))
    brake = min(p.a_max, fit.decel) if fit.decel > 0 else p.a_max
    tried: list = []
    for share in SHARES:
        accel = round(share * brake, 2)
        lag = p.tau + p.delay + accel / p.j_max
        found = False
        for margin in (0.0, 0.05):
            for factor in (1.0, 1.25, 1.5, 2.0):
                latency = round(lag * factor + 2 * DT, 3)
                options = VehicleOptions(a_max=accel, latency=latency, margin=margin,
                                         shaper=Shaper(accel), region_speed="max")  # fmt: skip
                result = attack(vehicle, options, worlds)
                speed = leg_speed(leg_flight(vehicle, options)) if result["contacts"] == 0 else None
                tried.append((options, result, speed))
                if log is not None:
                    fly = (
                        "" if speed is None else f"; R3 along hallway-1's first leg {speed:.2f} m/s"
                    )
                    log(f"  a_max = shaper {accel:g} m/s², latency {latency:g} s, margin "
                        f"{margin:g} m: {result['contacts']} of {result['trials']} attack "
                        f"trials touched{fly}")  # fmt: skip
                if speed is not None:
                    found = True
                    break
            if found:
                break
    safe = [(o, r, v) for o, r, v in tried if v is not None]
    if not safe:
        raise TuneError(
            f"{fit.params}: no option tried keeps the fitted vehicle off the walls "
            f"(the last: {tried[-1][1]['contacts']} contacts); the vehicle may not stop when told"
        )
    options, result, _ = max(safe, key=lambda item: item[2])
    return options, result, tried


# -- the whole job ---------------------------------------------------------------------------


def tune(path, out, *, cmd_topic="/cmd_vel", odom_topic="/odom", worlds=None, echo=None):
    """Read, fit, check and write (module notes). Returns ``(fit, options, result)``."""
    echo = echo or (lambda line: None)
    out = Path(out)
    if out.suffix.lower() != ".toml":
        raise TuneError(f"{out}: the output must be a .toml file (the --config it writes)")
    try:  # before a minute of work: the output directory must be writable
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise TuneError(f"{out}: cannot write there: {exc.strerror or exc}") from None
    if not os.access(out.parent, os.W_OK):
        raise TuneError(f"{out}: cannot write there: {out.parent} is not writable")
    log = read_flight_log(path, cmd_topic=cmd_topic, odom_topic=odom_topic)
    fit = fit_lag(log)
    p = fit.params
    echo(f"fitted lag: delay {p.delay:g} s, tau {p.tau:g} s, a_max {p.a_max:g} m/s², j_max "
         f"{p.j_max:g} m/s³; velocity RMSE {fit.rmse:.3f} m/s, R² {fit.r2:.3f} "
         f"({fit.seconds:.1f} s of log)")  # fmt: skip
    if not fit.r2 > 0.8:
        raise TuneError(
            f"{path}: the lag model explains only R² = {fit.r2:.2f} of the velocity; no "
            "recommendation from a fit this poor (is the command the vehicle's set-point?)"
        )
    echo("checking options under the attack programs on the fitted vehicle:")
    options, result, tried = recommend(fit, worlds, log=echo)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(out, _toml(fit, options, path))
    figure = out.with_suffix(".png")
    _plot(log, fit, figure)
    write_atomic(out.with_suffix(".md"), _report(path, fit, options, result, tried, figure))
    return fit, options, result


def _toml(fit: LagFit, options: VehicleOptions, source) -> str:
    p = fit.params
    return (
        f"# vsrc tune {source}: lag delay {p.delay:g} s, tau {p.tau:g} s, a_max {p.a_max:g} "
        f"m/s², j_max {p.j_max:g} m/s³ (velocity RMSE {fit.rmse:.3f} m/s, R² {fit.r2:.3f})\n"
        "schema_version = 1\n\n[params]\n"
        f"a_max = {options.a_max!r}\nlatency = {options.latency!r}\nmargin = {options.margin!r}\n"
        "\n[controller]\n"
        f"shaper_accel = {options.shaper.accel!r}\n"  # type: ignore[union-attr]
        f'region_speed = "{options.region_speed}"\n'
    )


def _plot(log: FlightLog, fit: LagFit, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = fit.params
    model = _simulate(np.array([p.tau, p.delay, p.a_max, p.j_max]), log.cmd, log.v[0].copy(), DT)
    fig, axes = plt.subplots(2, 1, figsize=(9, 5), sharex=True, constrained_layout=True)
    for i, ax in enumerate(axes):
        ax.plot(log.t, log.cmd[:, i], color="0.6", lw=1, label="command")
        ax.plot(log.t, log.v[:, i], lw=1, label="flown (log)")
        ax.plot(log.t, model[:, i], lw=1, ls="--", label="fitted lag")
        ax.set_ylabel(f"v{'xy'[i]} [m/s]")
    axes[0].set_title(f"delay {p.delay:g} s, τ {p.tau:g} s, a_max {p.a_max:g} m/s², "
                      f"RMSE {fit.rmse:.3f} m/s, R² {fit.r2:.3f}")  # fmt: skip
    axes[0].legend(fontsize=8, loc="upper right")
    axes[1].set_xlabel("time [s]")
    data = fig_bytes(fig)
    plt.close(fig)
    write_atomic(path, data)


def fig_bytes(fig) -> bytes:
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    return buf.getvalue()


def _report(source, fit, options, result, tried, figure) -> str:
    p = fit.params
    lines = [
        f"# vsrc tune: {source}",
        "",
        "## The vehicle, fitted as `lag`",
        "",
        "| delay | τ | a_max | j_max | velocity RMSE | R² | largest accel. / decel. in the log |",
        "|---:|---:|---:|---:|---:|---:|---:|",
        f"| {p.delay:g} s | {p.tau:g} s | {p.a_max:g} m/s² | {p.j_max:g} m/s³ | "
        f"{fit.rmse:.3f} m/s | {fit.r2:.3f} | {fit.accel:.2f} / {fit.decel:.2f} m/s² |",
        "",
        f"![measured and fitted velocity]({Path(figure).name})",
        "",
        "## The options, checked under the attack programs on the fitted vehicle",
        "",
        "R1–R3, every program in the four hallways, ghost walls (contact: closer than R − 1 mm).",
        "",
        "| a_max = shaper accel | latency | margin | contacts | least clearance | "
        "R3 along hallway-1's first leg |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    for o, r, v in tried:
        speed = "—" if v is None else f"{v:.2f} m/s"
        lines.append(f"| {o.a_max:g} m/s² | {o.latency:g} s | {o.margin:g} m | "
                     f"{r['contacts']} of {r['trials']} | "
                     f"{1000 * r['least']:.1f} mm | {speed} |")  # fmt: skip
    lines += [
        "",
        f"Recommended (written to the `.toml`): `a_max` = shaper `accel` = {options.a_max:g} "
        f"m/s², `latency` {options.latency:g} s, `margin` {options.margin:g} m, "
        f"`region_speed` = {options.region_speed}: of the safe candidates, the one that "
        "flies hallway-1's first leg fastest. Shown on the fitted model only: fly the "
        "attack programs on the real vehicle (or its own simulator) before trusting it.",
    ]
    return "\n".join(lines) + "\n"
