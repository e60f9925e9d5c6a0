"""``vsrc simulate``, ``vsrc worlds`` and ``vsrc world show``: files, summaries, clean errors."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

os.environ.setdefault("MPLBACKEND", "Agg")

from vsrc.cli import main  # noqa: E402
from vsrc.engine.output import load_trial_log, trial_record  # noqa: E402
from vsrc.engine.trial import run_trial  # noqa: E402
from vsrc.pilots import ReplayPilot  # noqa: E402
from vsrc.sim.world import load_world, world_names  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"


def run(*args: str):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture
def replay_csv(tmp_path) -> Path:
    """300 ticks of full stick right, then 50 at rest (the replay then rests anyway)."""
    path = tmp_path / "replay.csv"
    rows = ["1,0,0"] * 300 + ["0,0,0"] * 50
    path.write_text("stick_x,stick_y,button\n" + "\n".join(rows) + "\n")
    return path


# --- vsrc simulate ---------------------------------------------------------------------


@pytest.mark.parametrize("method", ["C", "R3"])
def test_simulate_writes_the_trial_and_matches_run_trial(method, replay_csv, tmp_path):
    out = tmp_path / "runs" / method
    result = run(
        "simulate",
        "--world=hallway-1",
        f"--method={method}",
        f"--pilot=replay:{replay_csv}",
        "--seed=3",
        "--max-time=4",
        f"--out={out}",
    )
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.iterdir()) == [
        "log.parquet",
        "metrics.json",
        "trajectory.png",
    ]
    assert (out / "trajectory.png").read_bytes()[:8] == PNG

    direct = run_trial("hallway-1", method, ReplayPilot.from_file(replay_csv), seed=3, max_time=4.0)
    record = json.loads((out / "metrics.json").read_text())
    assert record == trial_record(direct)
    pd.testing.assert_frame_equal(load_trial_log(out), direct.log)

    lines = result.stdout.splitlines()
    assert lines[0] == f"hallway-1, method {method}, seed 3"
    m = direct.metrics
    assert f"  t_trial      {m.t_trial:.3f} s" in lines
    assert f"  d_total      {m.d_total:.3f} m" in lines
    assert f"  t_collision  {m.t_collision:.3f} s" in lines
    assert f"  d_overshoot  {m.d_overshoot:.3f} m" in lines
    assert "  completed    no (0 of 4 targets reached)" in lines
    assert lines[-3:] == [
        f"wrote {out / 'log.parquet'}",
        f"wrote {out / 'metrics.json'}",
        f"wrote {out / 'trajectory.png'}",
    ]


def test_simulate_passes_the_law_parameters_and_can_skip_the_figure(replay_csv, tmp_path):
    result = run(
        "simulate",
        "--world=hallway-2",
        "--method=H",
        f"--pilot=replay:{replay_csv}",
        "--max-time=1",
        "--S-c=2",
        "--no-figure",
        f"--out={tmp_path}",
    )
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "log.parquet",
        "metrics.json",
        "replay.csv",
    ]
    record = json.loads((tmp_path / "metrics.json").read_text())
    assert record["params"]["S_c"] == 2.0 and record["seed"] is None
    assert load_trial_log(tmp_path)["vx"].max() == pytest.approx(2.0)  # S_c·|P| = 2 m/s


def test_simulate_reads_a_world_file(replay_csv, tmp_path):
    world = load_world("hallway-3")
    path = tmp_path / "mine.toml"
    path.write_text(world.to_toml())
    result = run(
        "simulate",
        "--world",
        path,
        "--method=R2",
        f"--pilot=replay:{replay_csv}",
        "--max-time=0.5",
        "--out",
        tmp_path / "o",
        "--no-figure",
    )
    assert result.exit_code == 0, result.output
    assert json.loads((tmp_path / "o" / "metrics.json").read_text())["world"] == "hallway-3"


def simulate_error(tmp_path, **overrides):
    options = {
        "--world": "hallway-1",
        "--method": "C",
        "--pilot": "replay:unused.csv",
        "--max-time": "1",
        "--out": str(tmp_path / "out"),
        **overrides,
    }
    args = ["simulate"]
    for option, value in options.items():
        args += [option, str(value)]
    result = run(*args)
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    assert not (tmp_path / "out").exists()  # nothing written
    return result.stderr


def test_a_missing_replay_file_is_a_usage_error_naming_the_file(tmp_path):
    missing = tmp_path / "nope.csv"
    err = simulate_error(tmp_path, **{"--pilot": f"replay:{missing}"})
    assert f"Invalid value for '--pilot': {missing}: no such replay file" in err


def test_a_malformed_replay_file_names_the_column_and_row(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("stick_x,stick_y,button\n1,0,0\n1,abc,0\n")
    err = simulate_error(tmp_path, **{"--pilot": f"replay:{bad}"})
    assert "Invalid value for '--pilot'" in err
    assert f"{bad}: line 3, column stick_y: must be a number, got 'abc'" in err


@pytest.mark.parametrize(
    ("spec", "expected"),
    [
        ("replay:", "pilot spec 'replay' needs a file"),
        (":x", "has no kind"),
        ("nosuchkind", "unknown pilot kind 'nosuchkind'; known: replay"),
        ("nosuchkind:a=1,b", "'b' is not key=value"),
    ],
)
def test_a_bad_pilot_spec_is_a_usage_error(tmp_path, spec, expected):
    err = simulate_error(tmp_path, **{"--pilot": spec})
    assert "Invalid value for '--pilot'" in err and expected in err


def test_an_unknown_world_is_a_usage_error_listing_the_built_ins(tmp_path):
    err = simulate_error(tmp_path, **{"--world": "hallway-9"})
    assert "Invalid value for '--world': hallway-9: no built-in world 'hallway-9'" in err
    assert "hallway-1, hallway-2, hallway-3, hallway-4" in err


def test_a_malformed_world_file_is_a_usage_error_naming_file_and_field(tmp_path):
    world = load_world("hallway-1")
    path = tmp_path / "broken.toml"
    path.write_text(world.to_toml().replace("radius = 0.2", "radius = -1", 1))
    err = simulate_error(tmp_path, **{"--world": path})
    assert f"Invalid value for '--world': {path}: targets[0].radius" in err
    path.write_text("schema_version = 1\nname = [\n")
    err = simulate_error(tmp_path, **{"--world": path})
    assert f"Invalid value for '--world': {path}: invalid TOML" in err


def test_an_unknown_method_is_a_usage_error(tmp_path):
    err = simulate_error(tmp_path, **{"--method": "R4"})
    assert "Invalid value for '--method': 'R4' is not one of 'C', 'H', 'R1', 'R2', 'R3'" in err


@pytest.mark.parametrize(
    ("option", "value", "expected"),
    [
        ("--max-time", "0", "Invalid value for '--max-time'"),
        ("--max-time", "1e9", "Invalid value for '--max-time'"),
        ("--a-max", "-1", "Invalid value for '--a-max': Params.a_max must be > 0"),
        ("--seed", "x", "Invalid value for '--seed'"),
    ],
)
def test_bad_numbers_are_usage_errors(tmp_path, option, value, expected):
    assert expected in simulate_error(tmp_path, **{option: value})


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("--seed", "-3"),  # said "expected non-negative integer", naming no option
        ("--seed", str(2**63)),
        ("--seed", "1.5"),
        ("--seed", "nan"),
        ("--max-time", "nan"),  # click.FloatRange lets NaN through
        ("--max-time", "inf"),
        ("--max-time", "-1"),
        ("--max-time", "abc"),
        ("--max-time", "1e400"),
        ("--S-c", "nan"),
        ("--P-c", "inf"),
        ("--robot-radius", "-0.1"),
        ("--robot-radius", "1e308"),  # accepted by Params, refused by the world check
        ("--a-max", "abc"),
        ("--d-c", "-inf"),
        ("--s-d", "nan"),
        ("--latency", "-1"),
        ("--margin", "nan"),
        ("--sensor", "lidar:beams=nan"),
        ("--sensor", "sonar"),
        ("--method", "r3"),
    ],
)
def test_every_bad_option_value_is_one_usage_error_line_naming_the_option(
    tmp_path, replay_csv, option, value
):
    err = simulate_error(tmp_path, **{"--pilot": f"replay:{replay_csv}", option: value})
    assert f"Invalid value for '{option}'" in err, err
    assert "Traceback" not in err
    assert [line for line in err.splitlines() if line.startswith("Error:")] == [
        err.splitlines()[-1]
    ]


def test_a_directory_or_missing_file_as_world_or_replay_names_the_option(tmp_path):
    folder = tmp_path / "dir.toml"
    folder.mkdir()
    err = simulate_error(tmp_path, **{"--world": folder})
    assert f"Invalid value for '--world': {folder}: is a directory, not a world file" in err
    err = simulate_error(tmp_path, **{"--world": tmp_path / "none.toml"})
    assert f"Invalid value for '--world': {tmp_path / 'none.toml'}: no such file" in err
    err = simulate_error(tmp_path, **{"--pilot": f"replay:{folder}"})
    assert f"Invalid value for '--pilot': {folder}: is a directory, not a replay file" in err


def test_a_replay_button_of_two_is_named_with_its_line_and_plain_value(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("stick_x,stick_y,button\n1,0,0\n1,0,2\n")
    err = simulate_error(tmp_path, **{"--pilot": f"replay:{bad}"})
    assert (
        f"Invalid value for '--pilot': {bad}: line 3, column button: must be 0 or 1, got 2" in err
    )
    assert "np.int64" not in err


def test_an_out_that_is_a_file_or_lies_under_one_is_refused_before_flying(tmp_path, replay_csv):
    err = simulate_error(tmp_path, **{"--pilot": f"replay:{replay_csv}", "--out": replay_csv})
    assert "Invalid value for '--out'" in err
    under = replay_csv / "sub"
    result = run(
        "simulate", "--world=hallway-1", "--method=C", f"--pilot=replay:{replay_csv}",
        "--max-time=1", f"--out={under}",
    )  # fmt: skip
    assert result.exit_code == 2
    assert f"Invalid value for '--out': cannot make directory {under}: {replay_csv} is a file" in (
        result.stderr
    )


def test_an_impossible_world_file_is_refused_with_the_reason(tmp_path):
    text = load_world("hallway-1").to_toml().replace("start = [2.0, 3.0]", "start = [8.0, 5.0]")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    err = simulate_error(tmp_path, **{"--world": path})
    assert (
        f"Invalid value for '--world': {path}: start: is on walls[1], closer than the robot "
        "radius 0.2 m" in err
    )


def test_a_robot_radius_too_large_for_the_world_names_world_and_radius(tmp_path, replay_csv):
    err = simulate_error(tmp_path, **{"--pilot": f"replay:{replay_csv}", "--robot-radius": "0.6"})
    assert "Invalid value for '--world' / '--robot-radius'" in err
    assert "targets[1]: is 0.5 m from walls[2], closer than the robot radius 0.6 m" in err


def test_a_log_replayed_in_another_world_warns_in_one_line_on_stderr(tmp_path, replay_csv):
    first = tmp_path / "first"
    result = run(
        "simulate", "--world=hallway-1", "--method=C", f"--pilot=replay:{replay_csv}",
        "--max-time=0.2", f"--out={first}", "--no-figure",
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    log = first / "log.parquet"
    result = run(
        "simulate", "--world=hallway-2", "--method=R3", f"--pilot=replay:{log}",
        "--max-time=0.2", f"--out={tmp_path / 'second'}", "--no-figure",
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    start = load_world("hallway-2").start
    assert result.stderr.splitlines() == [
        f"warning: {log} was recorded starting at (2, 3) m, but world 'hallway-2' starts at "
        f"({start[0]:g}, {start[1]:g}) m; replaying its inputs anyway"
    ]
    assert "UserWarning" not in result.output
    # in its own world: silent
    result = run(
        "simulate", "--world=hallway-1", "--method=R3", f"--pilot=replay:{log}",
        "--max-time=0.2", f"--out={tmp_path / 'third'}", "--no-figure",
    )  # fmt: skip
    assert result.exit_code == 0 and result.stderr == ""


def test_simulate_without_required_options_names_the_first_missing_one():
    result = run("simulate", "--world", "hallway-1")
    assert result.exit_code == 2
    assert "Missing option '--method'" in result.stderr


# --- vsrc worlds, vsrc world show ----------------------------------------------------


def test_worlds_lists_every_built_in_world_with_its_description():
    from vsrc.sim.world3d import load_world3d, world3d_names

    result = run("worlds")
    assert result.exit_code == 0
    lines = result.stdout.splitlines()
    assert [line.split()[0] for line in lines[:4]] == [
        "hallway-1",
        "hallway-2",
        "hallway-3",
        "hallway-4",
    ]
    assert list(world_names()) == [line.split()[0] for line in lines[:4]]
    assert list(world3d_names()) == [line.split()[0] for line in lines[4:]]  # then the 3D ones
    for line in lines:
        name, description = line.split(maxsplit=1)
        world = load_world(name) if name in world_names() else load_world3d(name)
        assert description == world.description
    # the 2D lines as they were: padded to the longest 2D name
    assert lines[0].startswith("hallway-1  Open room")


def test_world_show_draws_a_3d_world_as_a_plan_and_an_elevation(tmp_path):
    out = tmp_path / "shaft.png"
    result = run("world", "show", "shaft", "--out", out, "--route", "--dpi", "40")
    assert result.exit_code == 0, result.output
    assert result.stdout.strip() == str(out) and out.read_bytes()[:8] == PNG
    path = tmp_path / "w.toml"
    path.write_text('schema_version = 2\nname = "w"\ndescription = ""\nstart = [0, 0]\n')
    result = run("world", "show", path, "--out", tmp_path / "w.png")
    assert result.exit_code == 2
    assert f"{path}: exit: missing required key" in result.stderr
    assert not (tmp_path / "w.png").exists()


def test_world_show_writes_a_png_and_prints_its_path(tmp_path):
    out = tmp_path / "figs" / "h2.png"
    result = run("world", "show", "hallway-2", "--out", out, "--route", "--dpi", "40")
    assert result.exit_code == 0, result.output
    assert result.stdout.strip() == str(out)
    assert out.read_bytes()[:8] == PNG
    assert [p.name for p in out.parent.iterdir()] == ["h2.png"]  # no temporary file left


def test_world_show_defaults_to_the_world_name_in_the_current_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = run("world", "show", "hallway-4", "--dpi", "30")
    assert result.exit_code == 0, result.output
    assert result.stdout.strip() == "hallway-4.png"
    assert (tmp_path / "hallway-4.png").read_bytes()[:8] == PNG


def test_world_show_reads_a_file_and_rejects_a_bad_one(tmp_path):
    path = tmp_path / "w.toml"
    path.write_text(load_world("hallway-1").to_toml())
    result = run("world", "show", path, "--out", tmp_path / "w.svg")
    assert result.exit_code == 0, result.output
    assert (tmp_path / "w.svg").read_text().lstrip().startswith("<?xml")
    path.write_text("not toml [")
    result = run("world", "show", path, "--out", tmp_path / "x.png")
    assert result.exit_code == 2
    assert f"{path}: invalid TOML" in result.stderr
    assert not (tmp_path / "x.png").exists()


def test_world_show_rejects_an_unknown_world_and_an_unknown_suffix(tmp_path):
    result = run("world", "show", "nowhere")
    assert result.exit_code == 2 and "no built-in world 'nowhere'" in result.stderr
    result = run("world", "show", "hallway-1", "--out", tmp_path / "a.xyz")
    assert result.exit_code == 2 and "Invalid value for '--out'" in result.stderr


def test_group_help_lists_the_new_subcommands():
    result = run("--help")
    for name in ("simulate", "worlds", "world"):
        assert name in result.stdout


@pytest.mark.parametrize("walls", ["solid", "ghost", None])
def test_simulate_walls_option_flies_solid_by_default_or_ghost(walls, tmp_path):
    """Full stick up under C in hallway-1: solid walls hold the robot in the world."""
    replay = tmp_path / "up.csv"
    replay.write_text("stick_x,stick_y,button\n" + "0,1,0\n" * 600)
    out = tmp_path / "out"
    extra = [] if walls is None else [f"--walls={walls}"]
    result = run("simulate", "--world=hallway-1", "--method=C", f"--pilot=replay:{replay}",
                 "--max-time=6", "--no-figure", f"--out={out}", *extra)  # fmt: skip
    assert result.exit_code == 0, result.output
    direct = run_trial("hallway-1", "C", ReplayPilot.from_file(replay), max_time=6.0,
                       walls=walls or "solid")  # fmt: skip
    pd.testing.assert_frame_equal(load_trial_log(out), direct.log)
    record = json.loads((out / "metrics.json").read_text())
    assert (record["t_collision"] > 4.0) == (walls != "ghost")


def test_simulate_rejects_an_unknown_walls_value(tmp_path, replay_csv):
    result = run("simulate", "--world=hallway-1", "--method=C", f"--pilot=replay:{replay_csv}",
                 "--walls=wood", f"--out={tmp_path / 'o'}")  # fmt: skip
    assert result.exit_code == 2
    assert "--walls" in result.output and "wood" in result.output


# --- --vehicle -----------------------------------------------------------------------------


def test_simulate_flies_the_vehicle_named_and_records_it(replay_csv, tmp_path):
    out = tmp_path / "slow"
    result = run(
        "simulate",
        "--world=hallway-1",
        "--method=C",
        f"--pilot=replay:{replay_csv}",
        "--max-time=1",
        "--vehicle=point-mass:a_max=20",
        "--no-figure",
        f"--out={out}",
    )
    assert result.exit_code == 0, result.output
    record = json.loads((out / "metrics.json").read_text())
    assert record["vehicle"] == "point-mass:a_max=20.0"
    log = load_trial_log(out / "log.parquet")
    assert log["vx"].iloc[1] == pytest.approx(0.2)  # 20 m/s² · 10 ms, not the law's 35
    mine = tmp_path / "mine"
    result = run("simulate", "--world=hallway-1", "--method=C", f"--pilot=replay:{replay_csv}",
                 "--max-time=1", "--vehicle=tests.engine.user_plants:FirstOrderLag",
                 "--no-figure", f"--out={mine}")  # fmt: skip
    assert result.exit_code == 0, result.output
    assert json.loads((mine / "metrics.json").read_text())["vehicle"] == (
        "tests.engine.user_plants:FirstOrderLag"
    )


@pytest.mark.parametrize(
    ("spec", "says"),
    [("jet", "unknown vehicle 'jet'"), ("point-mass:a_max=-1", "a_max must be a finite"),
     ("point-mass:warp=9", "unknown option 'warp=9'")],
)  # fmt: skip
def test_a_bad_vehicle_is_one_line_naming_the_option(spec, says, replay_csv, tmp_path):
    result = CliRunner().invoke(main, ["simulate", "--world=hallway-1", "--method=C",
                                       f"--pilot=replay:{replay_csv}", f"--vehicle={spec}",
                                       f"--out={tmp_path / 'x'}"])  # fmt: skip
    assert result.exit_code == 2 and "'--vehicle'" in result.output and says in result.output
    assert "Traceback" not in result.output and not (tmp_path / "x").exists()


def test_mavlink_sim_refuses_the_laws_a_max_for_its_vehicle():
    pytest.importorskip("pymavlink")
    result = CliRunner().invoke(main, ["mavlink-sim", "--listen", "udpout:127.0.0.1:1",
                                       "--a-max", "20", "--duration", "0.1"])  # fmt: skip
    assert result.exit_code == 2
    assert "--vehicle point-mass:a_max=20" in result.output and "Traceback" not in result.output
