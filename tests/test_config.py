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
