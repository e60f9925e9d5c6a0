"""vsrc tune: a vehicle from its flight log (vsrc.tune), and the options it writes."""

import math
import types

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from vsrc import RateController
from vsrc.cli import main
from vsrc.engine import run_trial
from vsrc.pilots import make_pilot
from vsrc.tune import TuneError, fit_lag, read_flight_log, recommend

TRUE = {"tau": 0.3, "delay": 0.08}


@pytest.fixture(scope="module")
def flown():
    """A trial on a lag vehicle the fit is not told about: C, a synthetic subject."""
    trial = run_trial("hallway-1", "C", make_pilot("synthetic:seed=2"), seed=2, max_time=30.0,
                      vehicle="lag:tau=0.3,delay=0.08")  # fmt: skip
    return pd.DataFrame({k: np.asarray(trial.columns[k]) for k in
                         ("t", "x", "y", "vx", "vy", "cmd_x", "cmd_y")})  # fmt: skip


def _noisy(frame, sigma=0.02, seed=0):
    rng = np.random.default_rng(seed)
    out = frame.copy()
    out["vx"] = out["vx"] + rng.normal(0, sigma, len(out))
    out["vy"] = out["vy"] + rng.normal(0, sigma, len(out))
    return out


def test_it_recovers_a_lag_vehicles_time_constant_and_delay_within_ten_percent(tmp_path, flown):
    path = tmp_path / "log.csv"
    _noisy(flown).to_csv(path, index=False)
    fit = fit_lag(read_flight_log(path))
    assert abs(fit.params.tau - TRUE["tau"]) <= 0.1 * TRUE["tau"]
    assert abs(fit.params.delay - TRUE["delay"]) <= 0.1 * TRUE["delay"]
    assert 0.015 < fit.rmse < 0.03 and fit.r2 > 0.99  # the noise, not the model


def test_a_vsrc_trial_log_is_a_flight_log(tmp_path, flown):
    path = tmp_path / "log.parquet"
    flown.to_parquet(path)
    fit = fit_lag(read_flight_log(path))
    assert abs(fit.params.tau - 0.3) < 0.01 and abs(fit.params.delay - 0.08) < 1e-9


def test_a_ros2_bag_of_cmd_vel_and_odom(tmp_path, flown):
    """Twist commands in the body frame, Odometry with its twist in the body frame and
    the pose's yaw (0.7 rad): turned into the odom frame, the same fit."""
    pytest.importorskip("rosbags")
    from tests.adapters.test_bag import TS, T, odom, write_bag

    yaw = 0.7
    c, s = math.cos(yaw), math.sin(yaw)
    messages = []
    for row in flown.itertuples():
        t = int(round(row.t * 1e9)) + 1_000_000_000
        bvx, bvy = c * row.vx + s * row.vy, -s * row.vx + c * row.vy
        messages.append(("/odom", "nav_msgs/msg/Odometry", t, odom(t, row.x, row.y, yaw, bvx, bvy)))
        bcx, bcy = c * row.cmd_x + s * row.cmd_y, -s * row.cmd_x + c * row.cmd_y
        V3 = T["geometry_msgs/msg/Vector3"]
        twist = T["geometry_msgs/msg/Twist"](linear=V3(x=bcx, y=bcy, z=0.0),
                                             angular=V3(x=0.0, y=0.0, z=0.0))  # fmt: skip
        messages.append(("/cmd_vel", "geometry_msgs/msg/Twist", t + 1000, twist))
    assert TS is not None
    bag = tmp_path / "bag"
    write_bag(bag, messages, "mcap")
    fit = fit_lag(read_flight_log(bag))
    # the command of tick k is stamped just after tick k's odometry, so the state at t_k
    # pairs with the command of tick k - 1: the fitted delay is the true one less a tick
    assert abs(fit.params.tau - 0.3) <= 0.03 and abs(fit.params.delay - 0.07) <= 0.008
    with pytest.raises(TuneError, match="no topic /twist"):
        read_flight_log(bag, cmd_topic="/twist")


def test_a_px4_ulog_reads_the_local_position_and_the_setpoint(tmp_path, flown, monkeypatch):
    """The ULog branch on pyulog's reader interface (a stand-in object: pyulog writes no
    logs): vehicle_local_position's vx, vy and trajectory_setpoint's velocity, both at
    their own microsecond stamps."""
    pyulog = pytest.importorskip("pyulog")
    us = (flown["t"].to_numpy() * 1e6).astype(np.uint64) + 5_000_000
    data = [
        types.SimpleNamespace(name="vehicle_local_position",
                              data={"timestamp": us + 500, "vx": flown["vx"].to_numpy(),
                                    "vy": flown["vy"].to_numpy()}),
        types.SimpleNamespace(name="trajectory_setpoint",
                              data={"timestamp": us, "velocity[0]": flown["cmd_x"].to_numpy(),
                                    "velocity[1]": flown["cmd_y"].to_numpy()}),
    ]  # fmt: skip
    monkeypatch.setattr(pyulog, "ULog", lambda path, names: types.SimpleNamespace(data_list=data))
    path = tmp_path / "flight.ulg"
    path.write_bytes(b"ULog")
    fit = fit_lag(read_flight_log(path))
    assert abs(fit.params.tau - 0.3) <= 0.03 and abs(fit.params.delay - 0.08) <= 0.008
    monkeypatch.setattr(
        pyulog, "ULog", lambda path, names: types.SimpleNamespace(data_list=data[:1])
    )
    with pytest.raises(
        TuneError, match="no trajectory_setpoint or vehicle_local_position_setpoint"
    ):
        read_flight_log(path)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda f: f.iloc[:200], "1.99 s of flight; at least 3 s are needed"),
        (lambda f: f.assign(cmd_x=1.0, cmd_y=0.0), "no excitation"),
        (lambda f: f.assign(vx=f["vx"].where(f.index != 50)), "velocity is not finite at row 50"),
        (lambda f: f.assign(t=f["t"].where(f.index != 40, 0.0)), "time t must increase"),
        (lambda f: f.drop(columns=["cmd_y"]), "missing column(s) cmd_y"),
    ],
)
def test_a_bad_log_is_one_line_and_no_recommendation(tmp_path, flown, change, message):
    path = tmp_path / "bad.csv"
    change(flown).to_csv(path, index=False)
    with pytest.raises(TuneError) as err:
        read_flight_log(path)
    assert message in str(err.value) and str(path) in str(err.value)
    assert "\n" not in str(err.value)
    out = CliRunner().invoke(main, ["tune", str(path), "--out", str(tmp_path / "x.toml")])
    assert out.exit_code == 1 and message in out.output and "Traceback" not in out.output
    assert not (tmp_path / "x.toml").exists()


def test_the_recommendation_keeps_the_fitted_vehicle_off_the_walls(tmp_path, flown):
    path = tmp_path / "log.csv"
    _noisy(flown).to_csv(path, index=False)
    fit = fit_lag(read_flight_log(path))
    options, result, tried = recommend(fit, worlds=("hallway-1",))
    assert result["contacts"] == 0 and result["trials"] == 57
    assert options.shaper is not None and options.shaper.accel == options.a_max
    assert options.latency >= fit.params.tau + fit.params.delay
    safe = [(o, v) for o, r, v in tried if v is not None]
    assert all(r["contacts"] > 0 for _, r, v in tried if v is None)
    assert (options, max(v for _, v in safe)) in safe  # the fastest of the safe ones


@pytest.mark.slow
def test_the_command_writes_the_config_the_report_and_the_figure(tmp_path, flown):
    path = tmp_path / "log.csv"
    _noisy(flown).to_csv(path, index=False)
    out = tmp_path / "quad.toml"
    result = CliRunner().invoke(main, ["tune", str(path), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "fitted lag: delay 0.08 s" in result.output
    ctl = RateController.from_config(out, "R3")
    assert ctl.region_speed == "max" and ctl.shaper.accel == ctl.params.a_max
    report = out.with_suffix(".md").read_text()
    assert "| 0.08 s |" in report and "0 of 228" in report and "m/s |" in report
    assert out.with_suffix(".png").read_bytes()[:4] == b"\x89PNG"


def test_an_output_that_cannot_be_written_is_one_line_before_any_work(tmp_path, flown):
    path = tmp_path / "log.csv"
    _noisy(flown).to_csv(path, index=False)
    blocker = tmp_path / "file"
    blocker.write_text("")
    out = CliRunner().invoke(main, ["tune", str(path), "--out", str(blocker / "x.toml")])
    assert out.exit_code == 1 and "cannot write there" in out.output
    assert "fitted lag" not in out.output and "Traceback" not in out.output
