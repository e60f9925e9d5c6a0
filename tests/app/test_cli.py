"""``vsrc fly`` and ``vsrc study run`` as click commands."""

import json
import os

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
        "--headless", "--frames", "20",
    ])  # fmt: skip
    assert out.exit_code == 0, out.output
    assert "stopped before the practice" in out.output and "run the same command" in out.output
    protocol = json.loads((tmp_path / "protocol.json").read_text())
    assert protocol["kind"] == "real" and protocol["subjects"]["4"]["sessions"][0]["input"] == (
        f"replay:{replay_csv}"
    )


def test_study_run_errors(tmp_path):
    runner = CliRunner()
    out = runner.invoke(run, ["--subject", "1", "--out", str(tmp_path), "--headless"])
    assert out.exit_code == 2 and "--headless needs --frames" in out.output
    out = runner.invoke(run, ["--subject", "1", "--out", str(tmp_path), "--methods", "C,X",
                              "--headless", "--frames", "1"])  # fmt: skip
    assert out.exit_code == 1 and "unknown method(s) X" in out.output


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
