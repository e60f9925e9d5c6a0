"""``vsrc fly`` and ``vsrc study run`` as click commands."""

import json
import os
import sys

import pytest
from click.testing import CliRunner

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
pygame = pytest.importorskip("pygame")

from tests.app import record_replay  # noqa: E402
from vsrc.cli.app import fly, run  # noqa: E402


@pytest.fixture(scope="module")
def replay_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "hallway-1-R3.csv"
    record_replay(path, "hallway-1", "R3")
    return path


@pytest.mark.slow
def test_fly_headless_replay_with_log_and_screenshot(tmp_path, replay_csv):
    shot = tmp_path / "img" / "fly.png"
    result = CliRunner().invoke(fly, [
        "--world", "hallway-1", "--method", "R3", "--input", f"replay:{replay_csv}",
        "--headless", "--frames", "900", "--hud", "--overlay", "--screenshot", str(shot),
        "--log", str(tmp_path / "run"),
    ])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "hallway-1, method R3: completed" in result.output
    for name in ("t_trial", "d_total", "t_collision", "d_overshoot"):
        assert name in result.output
    assert "completed    yes" in result.output
    assert "frames drawn at" in result.output
    assert shot.exists() and (tmp_path / "run" / "log.parquet").exists()
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["method"] == "R3"


def test_fly_usage_errors(tmp_path):
    runner = CliRunner()
    out = runner.invoke(fly, ["--headless"])
    assert out.exit_code == 2 and "--headless needs --frames" in out.output
    out = runner.invoke(fly, ["--input", "mouse", "--headless", "--frames", "1"])
    assert out.exit_code == 2 and "unknown input 'mouse'" in out.output
    out = runner.invoke(fly, ["--world", str(tmp_path / "none.toml"), "--headless",
                              "--frames", "1"])  # fmt: skip
    assert out.exit_code == 2 and "--world" in out.output
    out = runner.invoke(fly, ["--screenshot", "a.jpg", "--headless", "--frames", "1"])
    assert out.exit_code == 2 and ".png" in out.output
    out = runner.invoke(fly, ["--size", "100x100"])
    assert out.exit_code == 2 and "at least 640x480" in out.output


def test_fly_that_never_moves(tmp_path):
    path = tmp_path / "still.csv"
    path.write_text("stick_x,stick_y,button\n0,0,0\n")
    out = CliRunner().invoke(fly, ["--input", f"replay:{path}", "--headless", "--frames", "5",
                                   "--log", str(tmp_path / "run")])  # fmt: skip
    assert out.exit_code == 0, out.output
    assert "never moved" in out.output and not (tmp_path / "run").exists()


def test_study_run_stops_when_the_frames_run_out_and_says_how_to_go_on(tmp_path, replay_csv):
    out = CliRunner().invoke(run, [
        "--subject", "4", "--out", str(tmp_path), "--methods", "R3,C", "--worlds", "hallway-1",
        "--repetitions", "1", "--input", f"replay:{replay_csv}", "--practice-seconds", "1",
        "--headless", "--frames", "20", "--no-consent", "--no-demographics",
    ])  # fmt: skip
    assert out.exit_code == 0, out.output
    assert "stopped before the practice" in out.output and "run the same command" in out.output
    assert "no consent screen (--no-consent)" in out.output
    protocol = json.loads((tmp_path / "protocol.json").read_text())
    assert protocol["kind"] == "real" and protocol["subjects"]["4"]["sessions"][0]["input"] == (
        f"replay:{replay_csv}"
    )
    assert protocol["subjects"]["4"]["consent"]["how"] == "outside the app"


def test_study_run_errors(tmp_path):
    runner = CliRunner()
    out = runner.invoke(run, ["--subject", "1", "--out", str(tmp_path), "--headless"])
    assert out.exit_code == 2 and "--headless needs --frames" in out.output
    out = runner.invoke(run, ["--subject", "1", "--out", str(tmp_path), "--methods", "C,X",
                              "--headless", "--frames", "1", "--no-consent"])  # fmt: skip
    assert out.exit_code == 1 and "unknown method(s) X" in out.output


def _run_errors(tmp_path, *args):
    base = ["--subject", "1", "--out", str(tmp_path / "study"), "--headless", "--frames", "1"]
    out = CliRunner().invoke(run, [*base, *args])
    lines = [line for line in out.output.splitlines() if line.startswith("Error")]
    return out.exit_code, out.output, lines


def test_study_run_needs_a_consent_decision(tmp_path):
    """Neither --consent nor --no-consent (or both): a usage error, and nothing is made."""
    code, output, errors = _run_errors(tmp_path)
    assert code == 2 and errors == [
        "Error: give --consent FILE (the text the subject reads and accepts first) or "
        "--no-consent (consent taken outside the app, e.g. on paper)"
    ]
    consent = tmp_path / "consent.md"
    consent.write_text("# Consent\n\nYes?\n")
    code, output, errors = _run_errors(tmp_path, "--consent", str(consent), "--no-consent")
    assert code == 2 and "not both" in output
    code, output, errors = _run_errors(tmp_path, "--no-demographics", "--demographics", "x.toml",
                                       "--no-consent")  # fmt: skip
    assert code == 2 and "not both" in output
    assert not (tmp_path / "study").exists()


@pytest.mark.parametrize(
    ("content", "option", "message"),
    [
        (None, "--consent", "no such consent file"),
        (b"\xff\xfe\x00bad", "--consent", "not UTF-8 text (byte 0xff at offset 0)"),
        (b"  \n\n", "--consent", "the consent file is empty"),
        (None, "--demographics", "no such demographics form"),
        (
            b"[[item]]\nid = 'age'\nquestion = 'Age?'\nchoices = 'young'\n",
            "--demographics",
            "item 1 (age): choices: must be a non-empty list of strings",
        ),
        (b"titel = 'x'\n", "--demographics", "unknown key 'titel'"),
    ],
)
def test_study_run_bad_form_files_are_one_line(tmp_path, content, option, message):
    path = tmp_path / ("consent.md" if option == "--consent" else "form.toml")
    if content is not None:
        path.write_bytes(content)
    extra = [] if option == "--consent" else ["--no-consent"]
    code, output, errors = _run_errors(tmp_path, option, str(path), *extra)
    assert code == 2 and len(errors) == 1 and message in errors[0] and option in errors[0]
    assert "Traceback" not in output and not (tmp_path / "study").exists()


def test_lsl_without_pylsl_is_one_line_naming_the_extra(tmp_path, monkeypatch):
    """--lsl on a machine without pylsl: one line, before any window or file."""
    monkeypatch.setitem(sys.modules, "pylsl", None)  # import pylsl raises ImportError
    code, output, errors = _run_errors(tmp_path, "--no-consent", "--lsl")
    assert code == 1 and errors == ["Error: the LSL streams need pylsl: pip install 'vsrc[lsl]'"]
    assert not (tmp_path / "study").exists()
    out = CliRunner().invoke(fly, ["--headless", "--frames", "2", "--input", "keyboard", "--lsl"])
    assert out.exit_code == 1 and "pip install 'vsrc[lsl]'" in out.output


@pytest.mark.parametrize(
    ("args", "option"),
    [
        (["--max-time", "1e300"], "--max-time"),
        (["--max-time", "nan"], "--max-time"),
        (["--fps", "inf"], "--fps"),
        (["--dead-zone", "nan"], "--dead-zone"),
        (["--S-c", "nan"], "--S-c"),
        (["--robot-radius", "-1"], "--robot-radius"),
    ],
)
def test_fly_bad_options_are_one_line_naming_the_option(args, option):
    from click.testing import CliRunner

    out = CliRunner().invoke(fly, ["--headless", "--frames", "2", "--input", "keyboard", *args])
    assert out.exit_code == 2 and option in out.output and "Traceback" not in out.output


def test_fly_on_a_vehicle_with_the_filters_options(tmp_path, replay_csv):
    """vsrc fly --vehicle lag --shaper 3: the log's first command is 3 m/s² × 10 ms and
    metrics.json names the vehicle."""
    import pandas as pd

    result = CliRunner().invoke(fly, [
        "--world", "hallway-1", "--method", "R3", "--input", f"replay:{replay_csv}",
        "--headless", "--frames", "300", "--vehicle", "lag", "--shaper", "3",
        "--region-speed", "max", "--a-max", "3", "--log", str(tmp_path / "run"),
    ])  # fmt: skip
    assert result.exit_code == 0, result.output
    log = pd.read_parquet(tmp_path / "run" / "log.parquet")
    speed = (log["cmd_x"] ** 2 + log["cmd_y"] ** 2) ** 0.5
    assert abs(speed.iloc[0] - 0.03) < 1e-9
    assert (speed.diff().abs().dropna() <= 0.03 + 1e-9).all()
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["vehicle"].startswith("lag:")


# --- 3D worlds -------------------------------------------------------------------------------


def _gl() -> bool:
    from vsrc.app import fpv

    try:
        fpv.gl_context()
    except (ImportError, fpv.FpvError):
        return False
    return True


@pytest.mark.parametrize(
    "view",
    ["top", *(pytest.param(v, marks=pytest.mark.skipif(not _gl(), reason="needs OpenGL"))
              for v in ("fpv", "split"))],
)  # fmt: skip
def test_fly_a_3d_world_headless_writes_the_screenshot(tmp_path, view):
    """vsrc fly WORLD --view V --headless --frames N --screenshot FILE.png, for every view:
    the keyboard at rest, so the stick never moves; the PNG is the window's size."""
    shot = tmp_path / f"{view}.png"
    out = CliRunner().invoke(fly, ["window", "--view", view, "--input", "keyboard",
                                   "--headless", "--frames", "6", "--hud", "--overlay",
                                   "--screenshot", str(shot)])  # fmt: skip
    assert out.exit_code == 0, out.output
    assert f"window, method R3, view {view}: frames" in out.output
    assert "never moved" in out.output and f"wrote {shot}" in out.output
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert pygame.image.load(str(shot)).get_size() == (1280, 720)


def test_fly_a_3d_replay_with_its_log(tmp_path):
    from tests.app import record_replay3

    replay = tmp_path / "w.csv"
    record_replay3(replay, "window", "R3")
    out = CliRunner().invoke(fly, ["--world", "window", "--view", "top", "--input",
                                   f"replay:{replay}", "--headless", "--frames", "2000",
                                   "--log", str(tmp_path / "run")])  # fmt: skip
    assert out.exit_code == 0, out.output
    assert "window, method R3, view top: completed" in out.output
    for name in ("t_trial", "d_total", "t_contact", "d_overshoot", "clearance"):
        assert name in out.output
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["completed"] and metrics["t_contact"] == 0.0 and metrics["dims"] == 3


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["window", "--view", "side"], "'side' is not one of 'fpv', 'top', 'split'"),
        (["hallway-1", "--view", "fpv"], "fpv needs a 3D world; hallway-1 is a 2D world (its "
                                         "3D form is hallway-1-3d)"),
        (["hallway-1", "--view", "split"], "split needs a 3D world"),
        (["window", "--world", "window"], "give the world once"),
        (["window", "--axes", "0,1"], "a 3D world needs four axes"),
        (["hallway-1", "--axes", "3,4,0,1"], "a 2D world needs two axes"),
        (["window", "--axes", "0,1,2"], "give two axes X,Y (2D) or four"),
        (["window", "--sensor", "lidar"], "--sensor is for 2D worlds only"),
        (["window", "--vehicle", "tests.engine.user_plants:FirstOrderLag"],
         "a 3D flight: unknown 3D vehicle"),
        (["window", "--lsl"], "--lsl is for 2D worlds only"),
        (["window", "--render-scale", "0"], "--render-scale"),
        (["window", "--fov", "200"], "--fov"),
        (["nowhere-3d"], "no built-in world 'nowhere-3d'"),
        (["window", "--method", "NAV2-CM"], "NAV2-CM has no 3D form: Nav2's Collision Monitor"),
    ],
)  # fmt: skip
def test_fly_3d_bad_options_are_one_line(args, message):
    out = CliRunner().invoke(fly, [*args, "--input", "keyboard", "--headless", "--frames", "2"])
    assert out.exit_code == 2, out.output
    errors = [line for line in out.output.splitlines() if line.startswith("Error")]
    assert len(errors) == 1 and message in errors[0], out.output
    assert "Traceback" not in out.output


def test_fly_3d_without_moderngl_names_the_extra(monkeypatch):
    """Without moderngl the camera views are one line naming the extra; top still flies."""
    import builtins

    real = builtins.__import__

    def fake(name, *args, **kwargs):
        if name == "moderngl":
            raise ImportError("No module named 'moderngl'")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", fake)
    args = ["window", "--input", "keyboard", "--headless", "--frames", "2"]
    out = CliRunner().invoke(fly, args)
    assert out.exit_code == 1 and "pip install 'vsrc[fpv]'" in out.output
    assert CliRunner().invoke(fly, [*args, "--view", "top"]).exit_code == 0


def test_study_run_in_3d_writes_3d_trials(tmp_path):
    """vsrc study run --worlds window --view top: a 3D session (the keyboard at rest, so
    the frames run out in the first trial); the protocol records dims 3 and the view."""
    out = CliRunner().invoke(run, ["--subject", "1", "--out", str(tmp_path / "s"),
                                   "--no-consent", "--no-demographics", "--methods", "C,R3",
                                   "--worlds", "window", "--repetitions", "1", "--view", "top",
                                   "--practice-seconds", "0", "--input", "keyboard",
                                   "--headless", "--frames", "30"])  # fmt: skip
    assert out.exit_code == 0, out.output
    assert "stopped before the trial 1 of block 1" in out.output
    config = json.loads((tmp_path / "s" / "protocol.json").read_text())["config"]
    assert config["dims"] == 3 and config["view"] == "top" and config["worlds"] == ["window"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--worlds", "hallway-1,window"], "mixes 2D worlds (hallway-1) and 3D worlds (window)"),
        (["--worlds", "hallway-1", "--view", "fpv"], "view fpv needs 3D worlds"),
        (["--worlds", "window", "--practice-world", "hallway-2"], "needs a 3D practice world"),
        (["--worlds", "window", "--lsl"], "LSL streams carry 2D flights only"),
        (["--worlds", "window", "--axes", "0,1"], "a 3D world needs four axes"),
        (["--worlds", "window", "--methods", "C,NAV2-CM"], "methods: NAV2-CM has no 3D form"),
    ],
)  # fmt: skip
def test_study_run_3d_errors_are_one_line(tmp_path, args, message):
    out = CliRunner().invoke(run, ["--subject", "1", "--out", str(tmp_path / "s"),
                                   "--no-consent", "--input", "keyboard", "--headless",
                                   "--frames", "5", *args])  # fmt: skip
    assert out.exit_code in (1, 2), out.output
    errors = [line for line in out.output.splitlines() if line.startswith("Error")]
    assert len(errors) == 1 and message in errors[0], out.output


def test_fly_a_3d_world_on_the_lag_vehicle(tmp_path):
    """--vehicle lag[:…] flies the 3D lag vehicle (vsrc.sim.lag3d.Lag3D) with its
    parameters: at full forward stick its speed after 0.3 s is the lag's, not the point
    mass's (which reaches 5 m/s in 0.15 s)."""
    import pandas as pd

    replay = tmp_path / "fwd.csv"
    replay.write_text("stick_forward,stick_right,stick_climb,stick_yaw,button\n"
                      + "1,0,0,0,0\n" * 30)  # fmt: skip
    speeds = {}
    for vehicle in ("point-mass", "lag:tau=0.3"):
        out = CliRunner().invoke(fly, ["hallway-1-3d", "--view", "top", "--vehicle", vehicle,
                                       "--input", f"replay:{replay}", "--headless", "--frames",
                                       "40", "--log", str(tmp_path / vehicle)])  # fmt: skip
        assert out.exit_code == 0, out.output
        log = pd.read_parquet(tmp_path / vehicle / "log.parquet")
        speeds[vehicle] = float(log["vx"].iloc[29])
    assert speeds["point-mass"] > 4.5 and speeds["lag:tau=0.3"] < 0.8 * speeds["point-mass"]
