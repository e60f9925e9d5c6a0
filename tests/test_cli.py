"""The ``vsrc`` command line: worked examples, JSON output, clean errors, images."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from click.testing import CliRunner

os.environ.setdefault("MPLBACKEND", "Agg")

import vsrc  # noqa: E402
from vsrc.cli import main  # noqa: E402
from vsrc.points import save_points  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

# docs/method.md §5.3 worked examples (Table I defaults): inputs and V_d [m/s] per method.
WORKED = {
    "hallway": {
        "stick": "0.8,0.3",
        "position": "0,-0.1",
        "velocity": "2,0",
        "points": None,  # examples/hallway-case.csv
        "expected": {
            "C": (4, 1.5),
            "H": (4, 1.5),
            "R1": (0.347826, 0.130435),
            "R2": (4, 0.130435),
            "R3": (4, 0.260870),
        },
    },
    "wall ahead": {
        "stick": "1,0",
        "position": "0,0",
        "velocity": "3,0",
        "points": [(1.2, 0), (1.2, 0.6), (0, -0.45)],
        "expected": {
            "C": (5, 0),
            "H": (5, 0),
            "R1": (0.378788, 0),
            "R2": (1.320346, 0),
            "R3": (1.320346, 0),
        },
    },
    "backing away": {
        "stick": "-0.6,0.2",
        "position": "0,0",
        "velocity": "0,0",
        "points": [(0.3, 0), (0.3, 0.3)],
        "expected": {
            "C": (-3, 1),
            "H": (-3, 1),
            "R1": (-1, 0.333333),
            "R2": (-1, 1),
            "R3": (-3, 1),
        },
    },
}


def run(*args: str):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def case_args(name: str, tmp_path: Path) -> list[str]:
    case = WORKED[name]
    if case["points"] is None:
        csv = EXAMPLES / "hallway-case.csv"
    else:
        csv = tmp_path / "points.csv"
        save_points(csv, case["points"])
    return [
        f"--stick={case['stick']}",
        f"--position={case['position']}",
        f"--velocity={case['velocity']}",
        "--obstacles",
        str(csv),
    ]


def table_rows(output: str) -> dict[str, list[str]]:
    """The table's data rows, by method: cells between the box-drawing bars."""
    rows = {}
    for line in output.splitlines():
        cells = [c.strip() for c in line.strip().strip("│").split("│")]
        if len(cells) == 11 and cells[0] in vsrc.METHODS:
            rows[cells[0]] = cells
    return rows


# --- vsrc command: the worked examples ----------------------------------------------


@pytest.mark.parametrize("name", list(WORKED))
def test_command_table_reproduces_the_spec_worked_example(name, tmp_path):
    result = run("command", *case_args(name, tmp_path))
    assert result.exit_code == 0, result.output
    rows = table_rows(result.stdout)
    assert list(rows) == list(vsrc.METHODS)  # all five, in the paper's order
    for method, (vx, vy) in WORKED[name]["expected"].items():
        cells = rows[method]
        assert float(cells[1]) == pytest.approx(vx, abs=1e-6), method
        assert float(cells[2]) == pytest.approx(vy, abs=1e-6), method
        assert float(cells[3]) == pytest.approx((vx**2 + vy**2) ** 0.5, abs=1e-5), method


@pytest.mark.parametrize("name", list(WORKED))
def test_command_json_reproduces_the_spec_worked_example(name, tmp_path):
    result = run("command", *case_args(name, tmp_path), "--json")
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)  # stdout holds the JSON object and nothing else
    assert list(out["methods"]) == list(vsrc.METHODS)
    for method, expected in WORKED[name]["expected"].items():
        assert out["methods"][method]["velocity"] == pytest.approx(expected, abs=1e-6), method


def test_command_table_columns_match_the_library_for_the_hallway(tmp_path):
    """Every number in a row is the library's Command field at six decimals."""
    result = run("command", *case_args("hallway", tmp_path), "--method", "R3")
    cells = table_rows(result.stdout)["R3"]
    # Hallway R3 by hand: q* = (0, -0.5) on the near wall, x̂ = (0, -1) points at it,
    # C_r = 1 - 0.2/2.3, C_rx from the pushed-away wall side only.
    assert cells[4:9] == ["0.173913", "1.000000", "0.913043", "0.826087", "0.000000"]
    assert cells[9] == "(0, -1)"
    assert cells[10] == "(0, -0.5)"


def test_command_json_has_the_documented_keys_and_null_without_a_riskiest_point():
    result = run("command", "--stick", "1,0", "--position", "0,0", "--velocity", "0,0", "--json")
    out = json.loads(result.stdout)
    assert set(out) == {"inputs", "methods"}
    assert out["inputs"] == {
        "stick": [1.0, 0.0],
        "position": [0.0, 0.0],
        "velocity": [0.0, 0.0],
        "obstacles": None,
        "n_obstacles": 0,
        "params": {
            "S_c": 5.0,
            "P_c": 0.5,
            "robot_radius": 0.2,
            "a_max": 35.0,
            "d_c": 0.3,
            "s_d": 1.0,
            "latency": 0.0,
            "margin": 0.0,
        },
    }
    r3 = out["methods"]["R3"]
    assert set(r3) == {
        "velocity",
        "speed",
        "scale_x",
        "scale_y",
        "risk",
        "risk_x",
        "risk_y",
        "x_axis",
        "y_axis",
        "riskiest_point",
        "status",
    }
    assert r3["riskiest_point"] is None
    assert r3["status"] == "ok"
    assert r3["velocity"] == [5.0, 0.0]


def test_method_option_selects_laws_in_the_order_given(tmp_path):
    result = run("command", *case_args("hallway", tmp_path), "--method", "R3", "--method", "C")
    assert list(table_rows(result.stdout)) == ["R3", "C"]
    result = run("command", *case_args("hallway", tmp_path), "-h")
    assert "--method" in result.stdout


def test_param_options_reach_the_law():
    """C with S_c = 2: V_d = 2·P (docs/method.md §5)."""
    result = run(
        "command",
        "--stick=0.5,-0.25",
        "--position=0,0",
        "--velocity=0,0",
        "--S-c",
        "2",
        "--method",
        "C",
        "--json",
    )
    out = json.loads(result.stdout)
    assert out["methods"]["C"]["velocity"] == [1.0, -0.5]
    assert out["inputs"]["params"]["S_c"] == 2.0


def test_a_stick_outside_the_unit_square_is_clipped_with_a_warning_on_stderr():
    result = run("command", "--stick", "2,0", "--position", "0,0", "--velocity", "0,0", "--json")
    assert result.exit_code == 0
    assert "clip it to 1,0" in result.stderr
    assert json.loads(result.stdout)["methods"]["C"]["velocity"] == [5.0, 0.0]


# --- clean errors ---------------------------------------------------------------------

BASE = ["--stick", "1,0", "--position", "0,0", "--velocity", "0,0"]


def replace_option(args: list[str], option: str, value: str) -> list[str]:
    out = list(args)
    if option in out:
        out[out.index(option) + 1] = value
    else:
        out += [option, value]
    return out


@pytest.mark.parametrize(
    ("option", "value", "expected"),
    [
        ("--stick", "0.8", "Invalid value for '--stick': '0.8' is not X,Y"),
        ("--position", "a,b", "Invalid value for '--position': 'a,b' is not X,Y"),
        ("--velocity", "1,2,3", "Invalid value for '--velocity': '1,2,3' is not X,Y"),
        ("--stick", "nan,0", "Invalid value for '--stick': 'nan,0' must be two finite numbers"),
        ("--velocity", "inf,0", "'inf,0' must be two finite numbers"),
        ("--a-max", "0", "Invalid value for '--a-max': Params.a_max must be > 0"),
        ("--S-c", "-1", "Invalid value for '--S-c': Params.S_c must be >= 0"),
        ("--d-c", "abc", "Invalid value for '--d-c': 'abc' is not a valid float"),
        ("--method", "R4", "Invalid value for '--method': 'R4' is not one of"),
    ],
)
def test_bad_option_value_is_a_usage_error_naming_option_and_value(option, value, expected):
    result = run("command", *replace_option(BASE, option, value))
    assert result.exit_code == 2
    assert expected in result.stderr
    assert "Traceback" not in result.output


def test_a_bad_obstacle_file_is_a_usage_error_naming_file_line_and_field(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("x,y\n1,2\n3,zz\n")
    result = run("command", *BASE, "--obstacles", str(path))
    assert result.exit_code == 2
    assert f"Invalid value for '--obstacles': {path}, line 3, field 'y'" in result.stderr
    assert "'zz'" in result.stderr


def test_a_missing_obstacle_file_is_a_usage_error():
    result = run("command", *BASE, "--obstacles", "/no/such/file.csv")
    assert result.exit_code == 2
    assert "'--obstacles'" in result.stderr and "does not exist" in result.stderr


def test_a_value_error_from_the_library_is_a_clean_error_with_exit_code_1():
    """A velocity whose square overflows passes the option check but not the law."""
    result = run("command", "--stick=1,0", "--position=0,0", "--velocity=1e300,0")
    assert result.exit_code == 1
    assert result.stderr.strip() == "Error: velocity is too large to square, got [1e+300, 0.0]"


def test_missing_required_option_is_a_usage_error():
    result = run("command", "--stick", "1,0")
    assert result.exit_code == 2
    assert "Missing option '--position'" in result.stderr


# --- vsrc field ------------------------------------------------------------------------


def test_field_writes_a_png_creating_parent_directories_and_prints_its_path(tmp_path):
    out = tmp_path / "figs" / "deep" / "hallway.png"
    result = run("field", *case_args("hallway", tmp_path), "--out", str(out), "--dpi", "50")
    assert result.exit_code == 0, result.output
    assert result.stdout.strip() == str(out)
    data = out.read_bytes()
    assert data.startswith(b"\x89PNG\r\n\x1a\n") and len(data) > 1000
    assert sorted(p.name for p in out.parent.iterdir()) == ["hallway.png"]  # no temp left


@pytest.mark.parametrize("method", vsrc.METHODS)
def test_field_draws_every_method_with_and_without_obstacles(method, tmp_path):
    out = tmp_path / f"{method}.png"
    result = run(
        "field",
        "--stick=0,0",
        "--position=0,0",
        "--velocity=0,0",
        f"--method={method}",
        f"--out={out}",
        "--dpi=30",
    )
    assert result.exit_code == 0, result.output
    assert out.stat().st_size > 0


def test_field_takes_the_format_from_the_suffix(tmp_path):
    out = tmp_path / "f.svg"
    result = run("field", *BASE, "--out", str(out))
    assert result.exit_code == 0, result.output
    assert out.read_text().lstrip().startswith("<?xml")


def test_field_rejects_an_unknown_image_suffix_and_writes_nothing(tmp_path):
    out = tmp_path / "f.xyz"
    result = run("field", *BASE, "--out", str(out))
    assert result.exit_code == 2
    assert "Invalid value for '--out'" in result.stderr and ".png" in result.stderr
    assert not out.exists()


def test_field_rejects_bad_values_cleanly(tmp_path):
    result = run("field", *replace_option(BASE, "--stick", "x,1"), "--out", str(tmp_path / "a.png"))
    assert result.exit_code == 2
    assert "Invalid value for '--stick'" in result.stderr
    result = run("field", *BASE, "--dpi", "0", "--out", str(tmp_path / "a.png"))
    assert result.exit_code == 2
    assert "Invalid value for '--dpi'" in result.stderr


# --- the group ----------------------------------------------------------------------


def test_version_prints_the_package_version():
    result = run("--version")
    assert result.exit_code == 0
    assert result.stdout.strip() == f"vsrc {vsrc.__version__}"


def test_group_help_lists_the_subcommands():
    result = run("--help")
    assert result.exit_code == 0
    assert "command" in result.stdout and "field" in result.stdout


def test_the_lazy_listing_is_each_commands_own_help():
    """vsrc --help lists the subcommands from a table; each line is the command's own."""
    import importlib

    from vsrc.cli.main import COMMANDS

    assert set(COMMANDS) == set(main.list_commands(None))
    for name, (path, help_text) in COMMANDS.items():
        module, _, attribute = path.partition(":")
        command = getattr(importlib.import_module(module), attribute)
        assert command.name == name
        own = (command.help or "").strip().split("\n\n")[0].replace("\n", " ")
        assert " ".join(own.split()) == help_text, name


def test_vsrc_help_imports_no_numerics():
    """The root's help starts without numba, numpy, pandas or scipy (a fresh process)."""
    import subprocess
    import sys

    code = (
        "import sys\nfrom click.testing import CliRunner\nfrom vsrc.cli import main\n"
        "r = CliRunner().invoke(main, ['--help'])\nassert r.exit_code == 0, r.output\n"
        "print(sorted(m for m in ('numba', 'numpy', 'pandas', 'scipy') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


def test_the_console_script_freezes_the_collector_before_exit_and_main_does_not():
    """``vsrc`` (``vsrc.cli.main:run``) freezes what the command made out of the garbage
    collector on its way out, whatever the exit; ``main`` in-process does not."""
    import subprocess
    import sys

    code = (
        "import gc, sys\nfrom vsrc.cli.main import main, run\n"
        "sys.argv = ['vsrc', '--version']\n"
        "try:\n    main()\nexcept SystemExit:\n    pass\nprint(gc.get_freeze_count())\n"
        "for argv in (['vsrc', '--version'], ['vsrc', 'no-such-command']):\n"
        "    sys.argv = argv\n    gc.unfreeze()\n"
        "    try:\n        run()\n    except SystemExit as exc:\n"
        "        print(exc.code, gc.get_freeze_count() > 0)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    version = "vsrc " + vsrc.__version__
    assert out.stdout.split("\n") == [version, "0", version, "0 True", "2 True", ""], out


@pytest.mark.parametrize("name", ["PX4-CP", "AP-AVOID", "NAV2-CM", "SERVO", "CBF"])
def test_command_runs_one_tick_of_a_fresh_baseline_with_its_diagnostics(name, tmp_path):
    """vsrc command --method BASELINE: the command of one step of a fresh filter on the
    obstacles (what RateController(name, obstacles=…).step gives), and its diagnostics."""
    import numpy as np

    from vsrc import RateController

    wall = tmp_path / "wall.csv"
    save_points(wall, np.column_stack([np.full(201, 1.0), np.linspace(-1, 1, 201)]))
    args = ["command", "--stick", "1,0.2", "--position", "0,0", "--velocity", "0.5,0",
            "--obstacles", str(wall), "--method", name, "--method", "R3"]  # fmt: skip
    out = run(*args, "--json")
    assert out.exit_code == 0, out.output
    got = json.loads(out.stdout)["methods"]
    ctl = RateController(name, obstacles=np.column_stack([np.full(201, 1.0),
                                                          np.linspace(-1, 1, 201)]))  # fmt: skip
    want = ctl.step((1.0, 0.2), (0.0, 0.0), (0.5, 0.0))
    assert got[name]["velocity"] == want.velocity.tolist()
    assert got[name]["diagnostics"]["reason"] == ctl.diagnostics().reason
    assert "diagnostics" not in got["R3"]
    table = run(*args)
    assert table.exit_code == 0 and f"{name}: {ctl.diagnostics().reason}, scale" in table.stdout


# --- vsrc study analyze: bad input is one line -------------------------------------------


@pytest.fixture
def tiny_study_dir(tmp_path):
    from tests.analysis.synthetic import write_synthetic_study

    return write_synthetic_study(tmp_path / "study", n_subjects=2, logs_for=0, tlx=False,
                                 rankings=False)  # fmt: skip


def test_analyze_refuses_an_unknown_export_in_one_line(tiny_study_dir):
    result = run("study", "analyze", str(tiny_study_dir), "--export", "long")
    assert result.exit_code == 2
    assert "Error: Invalid value for '--export': 'long' is not 'wide'." in result.stderr
    assert "Traceback" not in result.output and not (tiny_study_dir / "report").exists()


def test_analyze_says_in_one_line_that_it_cannot_write_the_report(tiny_study_dir, tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    result = run("study", "analyze", str(tiny_study_dir), "--out", str(blocker / "report"))
    assert result.exit_code == 1
    (line,) = result.stderr.strip().splitlines()
    assert line == f"Error: {blocker / 'report'}: cannot write the report there: Not a directory"


def test_analyze_export_values_are_the_library_s():
    from vsrc.analysis.export import EXPORTS
    from vsrc.cli.study import EXPORTS as CLI_EXPORTS

    assert CLI_EXPORTS == EXPORTS
