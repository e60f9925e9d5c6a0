"""``--config FILE.toml``: Params (and the population) for every command (issue 10)."""

import json
import os

import pytest
from click.testing import CliRunner

os.environ.setdefault("MPLBACKEND", "Agg")

from vsrc.cli import main  # noqa: E402
from vsrc.config import Config, ConfigError, load_config  # noqa: E402

SITUATION = ["--stick", "1,0", "--position", "0,0", "--velocity", "0,0", "--json"]


def write(tmp_path, text: str):
    path = tmp_path / "run.toml"
    path.write_text(text)
    return path


def test_file_values_and_command_line_precedence(tmp_path):
    """The file sets S_c; an option on the command line wins over it."""
    path = write(tmp_path, "schema_version = 1\n[params]\nS_c = 2.0\nP_c = 0.25\n")
    out = CliRunner().invoke(main, ["command", *SITUATION, "--method", "C", "--config", path])
    assert out.exit_code == 0, out.output
    assert json.loads(out.output)["inputs"]["params"]["S_c"] == 2.0
    out = CliRunner().invoke(
        main, ["command", *SITUATION, "--method", "C", "--config", path, "--S-c", "3"]
    )
    doc = json.loads(out.output)
    assert doc["inputs"]["params"]["S_c"] == 3.0 and doc["inputs"]["params"]["P_c"] == 0.25
    assert doc["methods"]["C"]["velocity"] == [3.0, 0.0]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[params]\nS_c = -1\n", "S_c"),
        ("[params]\nspeed = 1\n", "[params].speed: unknown key"),
        ('[params]\nS_c = "fast"\n', "[params].S_c: must be a number"),
        ("[params]\nS_c = nan\n", "[params].S_c: must be finite"),
        ("[laws]\nS_c = 1\n", "laws: unknown table"),
        ("schema_version = 2\n", "schema_version"),
        ("[params\n", "invalid TOML"),
        ("[population]\ndelay = 9\n", "[population]"),
        ("[population]\nseed = 3\n", "[population].seed: unknown key"),
        ("params = 3\n", "must be a table"),
        ("[params]\nS_c = " + "9" * 400 + "\n", "[params].S_c: out of range"),
        ("[population]\ndelay = " + "9" * 400 + "\n", "[population].delay: out of range"),
        ("[params]\nS_c = " + "[" * 2000 + "]" * 2000 + "\n", "nested too deeply"),
    ],
)
def test_bad_files_are_one_line_naming_file_and_key(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_config(path)
    out = CliRunner().invoke(main, ["command", *SITUATION, "--config", path])
    assert out.exit_code == 2 and "Traceback" not in out.output
    assert "--config" in out.output and str(path) in out.output.replace("\n", "")


def test_missing_file_names_the_option(tmp_path):
    out = CliRunner().invoke(main, ["command", *SITUATION, "--config", tmp_path / "no.toml"])
    assert out.exit_code == 2 and "no such file" in out.output and "--config" in out.output


def test_population_table_merges_with_the_population_option():
    config = Config(population={"delay": 0.35, "lag": 0.1})
    assert config.population_spec() == "delay=0.35,lag=0.1"
    assert config.population_spec("delay=0.3, correction_gain=3") == (
        "delay=0.3,lag=0.1,correction_gain=3"
    )
    assert Config().population_spec() is None
    assert Config().population_spec("delay") == "delay"  # no file: the option as given


@pytest.mark.parametrize(
    "command",
    [
        ["command"],
        ["field"],
        ["simulate"],
        ["fly"],
        ["study", "run"],
    ],
)
def test_every_command_that_flies_a_law_takes_the_law_options(command):
    out = CliRunner().invoke(main, [*command, "--help"])
    assert out.exit_code == 0
    for flag in ("--config", "--S-c", "--P-c", "--robot-radius", "--a-max", "--d-c", "--s-d",
                 "--latency", "--margin"):  # fmt: skip
        assert flag in out.output, (command, flag)


@pytest.mark.parametrize(
    ("text", "named"),
    [('[params]\n"a\\nb" = 1\n', "[params].'a\\nb': unknown key"),
     ('"x\\ny" = 1\n', "'x\\ny': unknown table")],
)  # fmt: skip
def test_a_key_with_a_newline_is_named_on_one_line(tmp_path, text, named):
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as e:
        load_config(path)
    assert "\n" not in str(e.value) and named in str(e.value)


CONTROLLER = (
    "[params]\na_max = 6.0\nlatency = 0.3\n[controller]\nshaper_accel = 6.0\nshaper_jerk = inf\n"
    'region_speed = "max"\nscale_rate = 2.0\n'
)


def test_the_controller_table_builds_the_same_controller_as_the_api(tmp_path):
    """RateController.from_config(FILE, method) is the controller of --config FILE: the
    file's [params] and [controller]; keyword options win."""
    import numpy as np

    from vsrc import Params, RateController, Shaper

    path = write(tmp_path, CONTROLLER)
    ctl = RateController.from_config(path, "R3", obstacles=np.array([[2.0, 0.0]]))
    assert ctl.params == Params(a_max=6.0, latency=0.3)
    assert ctl.shaper == Shaper(6.0) and ctl.region_speed == "max" and ctl.scale_rate == 2.0
    again = RateController.from_config(path, "R3", region_speed="current")
    assert again.region_speed == "current"
    assert load_config(path).controller_options() == {
        "shaper": Shaper(6.0), "region_speed": "max", "scale_rate": 2.0,
    }  # fmt: skip
    with pytest.raises(ConfigError, match=r"\[controller\]: the filter's options are for"):
        RateController.from_config(path, "PX4-CP")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[controller]\nshaper_accel = 0\n", "[controller]: shaper accel must be a number > 0"),
        ("[controller]\nshaper_jerk = 5\n", "[controller].shaper_jerk: needs shaper_accel"),
        ("[controller]\nregion_speed = 1\n", "[controller].region_speed: must be one of"),
        ("[controller]\nshaper = 5\n", "[controller].shaper: unknown key; allowed: shaper_accel"),
        ("[controller]\nscale_rate = inf\n", "[controller].scale_rate: must be finite"),
    ],
)
def test_a_bad_controller_table_is_one_line_naming_the_key(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert message in str(err.value) and str(path) in str(err.value)


def test_simulate_takes_the_controller_options_from_the_file_and_the_command_line(tmp_path):
    """--config's [controller] shapes the command (its first step from rest is
    accel·dt); --shaper on the command line wins; a bad --shaper is one line."""
    import pandas as pd

    path = write(tmp_path, CONTROLLER)
    base = ["simulate", "--world", "hallway-1", "--method", "R3", "--pilot", "replay:",
            "--max-time", "1", "--no-figure"]  # fmt: skip
    rows = tmp_path / "stick.csv"
    rows.write_text("stick_x,stick_y,button\n" + "1.0,0.0,0\n" * 50)
    base[base.index("replay:")] = f"replay:{rows}"
    for extra, first in (([], 0.06), (["--shaper", "3"], 0.03)):
        out = CliRunner().invoke(main, [*base, "--config", path, *extra,
                                        "--out", tmp_path / str(first)])  # fmt: skip
        assert out.exit_code == 0, out.output
        log = pd.read_parquet(tmp_path / str(first) / "log.parquet")
        assert abs(log["cmd_x"].iloc[0] - first) < 1e-12
    out = CliRunner().invoke(main, [*base, "--shaper", "3,4,5", "--out", tmp_path / "x"])
    assert out.exit_code == 2
    assert "Invalid value for '--shaper': give ACCEL or ACCEL,JERK, got '3,4,5'" in out.output
