"""A simulated study directory never silently mixes results, and bad input never crashes.

Each test pins one rule of :func:`vsrc.study.simulate.simulate_study` on resume:
the worlds' content hashes, a missing or malformed ``protocol.json``, rows of
``trials.csv`` outside the plan, incomplete logs, stray temporaries, the directory
lock, and validation in the parent before anything is written. The studies are tiny
(one subject, C and R3, one flight each, 0.5 s) so that all of them take seconds.
"""

import fcntl
import hashlib
import json
import pickle
import shutil
from dataclasses import replace
from pathlib import Path

import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vsrc.sim.world import WorldError, load_world, save_world
from vsrc.study.simulate import StudyConfig, simulate_study
from vsrc.study.simulate import _fly_one as _REAL_FLY_ONE
from vsrc.study.storage import StudyDirError

TINY = StudyConfig(subjects=1, seed=3, methods=("C", "R3"), worlds=("hallway-1",),
                   repetitions=1, max_time=0.5)  # fmt: skip


def run(study, config=TINY, jobs=1):
    return simulate_study(study, config, jobs=jobs, progress=False)


@pytest.fixture(scope="module")
def done(tmp_path_factory):
    """A finished tiny study (2 trials), copied by :func:`study` for each test."""
    d = tmp_path_factory.mktemp("done")
    run(d)
    return d


@pytest.fixture
def study(done, tmp_path):
    d = tmp_path / "study"
    shutil.copytree(done, d)
    return d


def _protocol(d: Path) -> dict:
    return json.loads((d / "protocol.json").read_text())


# --- 1. the worlds' content hashes ------------------------------------------------------------


@pytest.fixture
def world_file(tmp_path):
    path = tmp_path / "my-hall.toml"
    save_world(load_world("hallway-1"), path)
    return path


def test_protocol_records_each_worlds_sha256_of_its_canonical_toml(study):
    world = load_world("hallway-1")
    entry = _protocol(study)["world_hashes"]["hallway-1"]
    assert entry["sha256"] == hashlib.sha256(world.to_toml().encode("utf-8")).hexdigest()
    assert entry["source"] == str(world.source)


def test_resume_refuses_a_world_edited_since_the_study_began(tmp_path, world_file):
    """Editing the start of a world file between a kill and the resume is refused."""
    config = replace(TINY, worlds=(str(world_file),))
    run(tmp_path / "s", config)
    old = _protocol(tmp_path / "s")["world_hashes"][str(world_file)]["sha256"]
    text = world_file.read_text()
    assert "start = [2.0, 3.0]" in text
    world_file.write_text(text.replace("start = [2.0, 3.0]", "start = [2.5, 3.0]"))
    new = hashlib.sha256(load_world(world_file).to_toml().encode()).hexdigest()
    with pytest.raises(StudyDirError) as info:
        run(tmp_path / "s", config)
    message = str(info.value)
    assert str(world_file) in message and old in message and new in message
    assert "\n" not in message


def test_resume_accepts_a_world_file_only_reformatted(tmp_path, world_file):
    """Comments and layout are not part of the hash; every value is."""
    config = replace(TINY, worlds=(str(world_file),))
    run(tmp_path / "s", config)
    world_file.write_text("# a comment\n\n" + world_file.read_text().replace(" = ", "   =   "))
    assert run(tmp_path / "s", config).n_run == 0


def test_a_protocol_without_world_hashes_is_refused_once_trials_exist(study):
    """Written by the previous version: the worlds cannot be checked, so no resume."""
    protocol = _protocol(study)
    del protocol["world_hashes"]
    (study / "protocol.json").write_text(json.dumps(protocol))
    with pytest.raises(StudyDirError, match="no world hashes.*new directory") as info:
        run(study)
    assert "protocol.json" in str(info.value)


def test_a_protocol_without_world_hashes_records_them_before_the_first_trial(study):
    protocol = _protocol(study)
    del protocol["world_hashes"]
    shutil.rmtree(study / "logs")
    (study / "trials.csv").unlink()
    (study / "protocol.json").write_text(json.dumps(protocol))
    assert run(study).n_run == 2
    assert "sha256" in _protocol(study)["world_hashes"]["hallway-1"]


# --- 2. a missing protocol beside results ------------------------------------------------------


@pytest.mark.parametrize("keep", ["trials.csv", "logs/*.json", "logs/*.parquet"])
def test_a_missing_protocol_beside_any_results_is_refused(study, keep):
    (study / "protocol.json").unlink()
    for path in [study / "trials.csv", *study.glob("logs/*")]:
        if not path.match(keep):
            path.unlink()
    with pytest.raises(StudyDirError, match="protocol.json") as info:
        run(study, replace(TINY, seed=4))  # another seed must not adopt the old rows
    assert "\n" not in str(info.value)
    assert not (study / "protocol.json").exists()


def test_a_missing_protocol_in_an_empty_directory_starts_a_study(tmp_path):
    (tmp_path / "s").mkdir()
    assert run(tmp_path / "s").n_run == 2


# --- 3. incomplete logs are redone -------------------------------------------------------------


def test_an_empty_or_truncated_log_is_redone_with_one_warning_each(study, capsys):
    before = (study / "trials.csv").read_bytes()
    logs = sorted(study.glob("logs/*.parquet"))
    good = logs[1].read_bytes()
    logs[0].write_bytes(b"")
    logs[1].write_bytes(good[: len(good) // 2])
    capsys.readouterr()
    assert run(study).n_run == 2
    warnings = capsys.readouterr().err.strip().splitlines()
    assert len(warnings) == 2
    assert all(any(log.name in w for w in warnings) for log in logs)
    assert (study / "trials.csv").read_bytes() == before
    assert logs[1].read_bytes() == good


def test_a_log_with_the_wrong_number_of_rows_is_redone(study, capsys):
    """A readable log of another length is not the trial its row describes."""
    logs = sorted(study.glob("logs/*.parquet"))
    short = pd.read_parquet(logs[0]).iloc[:10]
    from vsrc.engine.output import log_parquet_bytes

    logs[0].write_bytes(log_parquet_bytes(short))
    assert run(study).n_run == 1
    assert logs[0].name in capsys.readouterr().err


def test_the_bad_logs_row_is_dropped_from_trials_csv_at_once(study, monkeypatch):
    """Even if the redo is killed, trials.csv no longer lists the bad trial."""
    import vsrc.study.simulate as simulate

    log = sorted(study.glob("logs/*.parquet"))[0]
    log.write_bytes(b"PAR1")

    def killed(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(simulate, "run_trial", killed)
    with pytest.raises(KeyboardInterrupt):
        run(study)
    trials = pd.read_csv(study / "trials.csv")
    assert len(trials) == 1 and log.name not in trials["log"].iloc[0]
    assert not log.exists() and not log.with_suffix(".json").exists()


def test_a_trial_whose_pilot_never_moved_has_an_empty_log_and_resumes(study):
    """t_trial NaN (no command ever) means a log of 0 rows: done, not redone."""
    from vsrc.engine.output import log_parquet_bytes

    trials = pd.read_csv(study / "trials.csv")
    log = study / trials["log"][0]
    empty = pd.read_parquet(log).iloc[:0]
    log.write_bytes(log_parquet_bytes(empty))
    for c in ("t_trial", "d_total", "t_collision", "d_overshoot"):
        trials.loc[0, c] = float("nan")
    trials.to_csv(study / "trials.csv", index=False)
    assert run(study).n_run == 0
    log.with_suffix(".json").unlink()  # the row's own file is optional beside trials.csv
    assert run(study).n_run == 0


@pytest.mark.parametrize(
    ("t_trial", "rows"), [(0.0, 1), (0.49, 50), (11.98, 1199), (300.0, 30001), (float("nan"), 0)]
)
def test_expected_log_rows(t_trial, rows):
    from vsrc.study.storage import expected_log_rows

    assert expected_log_rows(t_trial) == rows


@pytest.mark.parametrize("t_trial", [-1.0, float("inf"), None, "x"])
def test_expected_log_rows_of_an_impossible_time_is_none(t_trial):
    from vsrc.study.storage import expected_log_rows

    assert expected_log_rows(t_trial) is None


def test_log_rows_is_none_for_any_unreadable_file(tmp_path):
    from vsrc.study.storage import log_rows

    assert log_rows(tmp_path / "missing.parquet") is None
    assert log_rows(tmp_path) is None  # a directory
    (tmp_path / "junk.parquet").write_bytes(b"\x00" * 100)
    assert log_rows(tmp_path / "junk.parquet") is None


# --- 4. stray temporaries and the lock ---------------------------------------------------------


def test_a_run_removes_the_temporaries_a_killed_run_left(study):
    strays = [study / ".trials.csv.abc123.tmp", study / "logs" / ".s01-x.parquet.q1.tmp"]
    for p in strays:
        p.write_bytes(b"half")
    assert run(study).n_run == 0
    assert not any(p.exists() for p in strays)


def test_a_second_concurrent_run_is_refused_at_once_and_deletes_nothing(study):
    stray = study / "logs" / ".s01-x.parquet.q1.tmp"
    stray.write_bytes(b"a live writer's file")
    with open(study / ".lock", "a") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(StudyDirError, match="another run") as info:
            run(study)
    assert ".lock" in str(info.value)
    assert stray.exists()
    assert run(study).n_run == 0  # the lock is free again


# --- 5. malformed protocol.json and trials.csv --------------------------------------------------


@pytest.mark.parametrize(
    ("text", "what"),
    [
        (b"[1, 2]", "not a JSON object"),
        (b'"study"', "not a JSON object"),
        (b"{}", "config"),
        (b'{"config": [1]}', "config"),
        (b"{", "not valid JSON"),
        (b"\xff\xfe\x00", "not valid JSON"),
        (b"", "not valid JSON"),
    ],
)
def test_a_malformed_protocol_is_one_line_naming_the_file(study, text, what):
    (study / "protocol.json").write_bytes(text)
    with pytest.raises(StudyDirError) as info:
        run(study)
    message = str(info.value)
    assert message.startswith(str(study / "protocol.json")) and what in message
    assert "\n" not in message


def test_malformed_world_hashes_are_refused_naming_the_field(study):
    protocol = _protocol(study)
    protocol["world_hashes"] = {"hallway-1": {"sha256": 5}}
    (study / "protocol.json").write_text(json.dumps(protocol))
    with pytest.raises(StudyDirError, match=r"protocol.json: world_hashes\['hallway-1'\].sha256"):
        run(study)


_json = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=5),
    lambda inner: (
        st.lists(inner, max_size=3)
        | st.dictionaries(
            st.sampled_from(["config", "world_hashes", "kind", "x"]), inner, max_size=3
        )
    ),
    max_leaves=8,
)


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(value=_json)
def test_any_other_protocol_content_is_a_study_dir_error(done, tmp_path_factory, value):
    d = tmp_path_factory.mktemp("fuzz")
    shutil.copytree(done, d, dirs_exist_ok=True)
    (d / "protocol.json").write_text(json.dumps(value))
    with pytest.raises(StudyDirError, match="protocol.json"):
        run(d)


@pytest.mark.parametrize(
    ("change", "what"),
    [
        ({"subject": 9}, "not in this study's plan"),
        ({"trial": 2}, "not in this study's plan"),
        ({"method": "R3"}, "method"),
        ({"world": "hallway-2"}, "world"),
        ({"seed": 1}, "seed"),
        ({"log": "../../elsewhere.parquet"}, "log"),
    ],
)
def test_a_trials_row_that_is_not_the_plans_is_refused_naming_file_and_row(study, change, what):
    trials = pd.read_csv(study / "trials.csv")
    for column, value in change.items():
        trials.loc[0, column] = value
    trials.to_csv(study / "trials.csv", index=False)
    with pytest.raises(StudyDirError) as info:
        run(study)
    message = str(info.value)
    assert message.startswith(f"{study / 'trials.csv'}: row 2:") and what in message


def test_a_repeated_trials_row_is_refused(study):
    trials = pd.read_csv(study / "trials.csv")
    pd.concat([trials, trials.iloc[[0]]]).to_csv(study / "trials.csv", index=False)
    with pytest.raises(StudyDirError, match=r"trials.csv: row 4: .*also row 2"):
        run(study)


def test_an_unreadable_trials_csv_is_a_study_dir_error(study):
    (study / "trials.csv").write_bytes(b"")
    with pytest.raises(StudyDirError, match="trials.csv"):
        run(study)


@settings(
    max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    subject=st.integers(0, 3),
    block=st.integers(0, 3),
    trial=st.integers(0, 3),
    method=st.sampled_from(["C", "R3", "H"]),
    world=st.sampled_from(["hallway-1", "hallway-2", ""]),
)
def test_any_extra_trials_row_is_refused_naming_its_row(
    done, tmp_path_factory, subject, block, trial, method, world
):
    """The plan has each trial once: an extra row is outside it, disagrees, or repeats."""
    d = tmp_path_factory.mktemp("rows")
    shutil.copytree(done, d, dirs_exist_ok=True)
    trials = pd.read_csv(d / "trials.csv")
    extra = trials.iloc[[0]].assign(subject=subject, block=block, trial=trial, method=method,
                                    world=world)  # fmt: skip
    pd.concat([trials, extra]).to_csv(d / "trials.csv", index=False)
    with pytest.raises(StudyDirError, match=r"trials.csv: (column \w+, )?row 4: "):
        run(d)


@pytest.mark.parametrize(
    "content", ["[1, 2]", "{", '{"subject": 1}', "seed=99", "completed=maybe", "d_total=far"]
)
def test_a_corrupt_row_file_is_redone(done, study, capsys, content):
    """A logs/NAME.json that is not the trial's row (not in trials.csv) is flown again."""
    trials = pd.read_csv(study / "trials.csv")
    trials.iloc[[1]].to_csv(study / "trials.csv", index=False)
    row_file = (study / trials["log"][0]).with_suffix(".json")
    if "=" in content:
        name, value = content.split("=")
        row = json.loads(row_file.read_text())
        row[name] = int(value) if value.isdigit() else value
        content = json.dumps(row)
    row_file.write_text(content)
    assert run(study).n_run == 1
    assert row_file.name in capsys.readouterr().err
    assert (study / "trials.csv").read_bytes() == (done / "trials.csv").read_bytes()


# --- 6. everything validated in the parent, worker failures as one line ------------------------


@pytest.mark.parametrize("jobs", [None, 2])
def test_a_missing_world_is_refused_before_anything_is_written(tmp_path, jobs):
    out = tmp_path / "new"
    with pytest.raises(WorldError, match="nope"):
        run(out, replace(TINY, worlds=("hallway-1", "nope")), jobs=jobs)
    assert not out.exists()


def test_cli_missing_world_is_one_line_and_no_directory(tmp_path):
    from click.testing import CliRunner

    from vsrc.cli import main

    out = tmp_path / "new"
    result = CliRunner().invoke(main, ["study", "simulate", "--subjects", "1", "--methods", "C,R3",
                                       "--worlds", "nope", "--out", str(out)])  # fmt: skip
    assert result.exit_code == 1 and isinstance(result.exception, SystemExit)
    assert result.output.count("\n") == 1 and "nope" in result.output
    assert "Traceback" not in result.output
    assert not out.exists()


def test_study_dir_error_survives_pickling():
    error = StudyDirError("DIR/trials.csv: row 3: method 'C' but the plan has 'R3'")
    again = pickle.loads(pickle.dumps(error))
    assert type(again) is StudyDirError and str(again) == str(error)


class _UnpicklableError(Exception):
    """Like WorldError: a custom __init__ that unpickling cannot call."""

    def __init__(self, source, field, reason):
        super().__init__(f"{source}: {field}: {reason}")


def _failing_fly_one(spec, pilot, config, world):
    """A trial that fails for R3 with an error that cannot be unpickled (module level,
    so a spawned worker can import it as well as a forked one inherits it)."""
    if spec.method == "R3":
        raise _UnpicklableError("w.toml", "walls", "broken")
    return _REAL_FLY_ONE(spec, pilot, config, world)  # bound at import: the unpatched one


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_failing_trial_is_one_line_naming_it(tmp_path, monkeypatch, jobs):
    import vsrc.study.simulate as simulate

    monkeypatch.setattr(simulate, "_fly_one", _failing_fly_one)
    with pytest.raises(StudyDirError) as info:
        run(tmp_path / "s", jobs=jobs)
    message = str(info.value)
    assert "s01-b2-t1-R3-hallway-1" in message and "broken" in message and "\n" not in message
    assert pickle.loads(pickle.dumps(info.value)).args == info.value.args
    monkeypatch.undo()
    assert run(tmp_path / "s", jobs=jobs).n_run == 1  # the C trial was kept


# --- 7. bounds and types -----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"subjects": 1001}, "subjects"),
        ({"subjects": 1_000_000_000}, "subjects"),
        ({"subjects": "3"}, "subjects"),
        ({"subjects": 2.0}, "subjects"),
        ({"subjects": True}, "subjects"),
        ({"seed": -3}, "seed"),
        ({"seed": 2**63}, "seed"),
        ({"seed": "0"}, "seed"),
        ({"seed": None}, "seed"),
        ({"max_time": 3600.5}, "max_time"),
        ({"max_time": 1e308}, "max_time"),
        ({"max_time": float("nan")}, "max_time"),
        ({"max_time": None}, "max_time"),
        ({"max_time": "60"}, "max_time"),
        ({"max_time": -1}, "max_time"),
        ({"repetitions": "2"}, "repetitions"),
        ({"repetitions": 101}, "repetitions"),
        ({"methods": "C,R3"}, "methods"),
        ({"methods": None}, "methods"),
        ({"methods": ("C", 3)}, "methods"),
        ({"worlds": None}, "worlds"),
        ({"worlds": "hallway-1"}, "worlds"),
        ({"worlds": ("hallway-1", 2)}, "worlds"),
        ({"params": None}, "params"),
        ({"params": {"S_c": 5}}, "params"),
        ({"sensor": 3}, "sensor"),
        ({"population": 3}, "population"),
        ({"scale_rate": "1"}, "scale_rate"),
    ],
)
def test_config_out_of_bounds_or_of_the_wrong_type_is_a_value_error_naming_the_field(kwargs, field):
    with pytest.raises(ValueError) as info:
        StudyConfig(**kwargs)
    assert str(info.value).startswith(field)


def test_config_at_its_bounds_is_accepted():
    StudyConfig(subjects=1000, seed=2**63 - 1, max_time=3600, methods=["C"], worlds=["hallway-1"])


@pytest.mark.parametrize("jobs", [0, 257, -1, 1.5, "2", True])
def test_jobs_out_of_bounds_is_refused_before_anything_is_written(tmp_path, jobs):
    with pytest.raises(ValueError, match="^jobs"):
        run(tmp_path / "s", jobs=jobs)
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize(
    ("args", "option"),
    [
        (["--subjects", "1000000000"], "--subjects"),
        (["--subjects", "0"], "--subjects"),
        (["--max-time", "1e308"], "--max-time"),
        (["--max-time", "1e300"], "--max-time"),
        (["--max-time", "nan"], "--max-time"),
        (["--max-time", "3601"], "--max-time"),
        (["--seed", "-3"], "--seed"),
        (["--seed", str(2**63)], "--seed"),
        (["--jobs", "0"], "--jobs"),
        (["--jobs", "257"], "--jobs"),
        (["--scale-rate", "inf"], "--scale-rate"),
        (["--scale-rate", "nan"], "--scale-rate"),
        (["--scale-rate", "0"], "--scale-rate"),
    ],
)
def test_cli_bounds_name_the_option_and_write_nothing(tmp_path, args, option):
    from click.testing import CliRunner

    from vsrc.cli import main

    out = tmp_path / "s"
    result = CliRunner().invoke(main, ["study", "simulate", *args, "--out", str(out)])
    assert result.exit_code == 2 and isinstance(result.exception, SystemExit)
    assert option in result.output and "Traceback" not in result.output
    assert not out.exists()


def test_cli_help_states_the_bounds():
    from click.testing import CliRunner

    from vsrc.cli import main

    text = " ".join(CliRunner().invoke(main, ["study", "simulate", "--help"]).output.split())
    for bound in ("1…1000", "≤ 3600", "< 2**63", "1…256", "finite"):
        assert bound in text, bound


_any_value = (
    st.none()
    | st.booleans()
    | st.integers()
    | st.floats()
    | st.text(max_size=12)
    | st.lists(st.text(max_size=6) | st.integers(), max_size=3)
    | st.tuples(st.sampled_from(["C", "R3", "R3-RL", "hallway-1", "x"]))
    | st.dictionaries(st.text(max_size=3), st.integers(), max_size=2)
)
_FIELDS = ["subjects", "seed", "methods", "worlds", "repetitions", "max_time", "params",
           "sensor", "scale_rate", "population", "walls"]  # fmt: skip


@settings(max_examples=300, deadline=None)
@given(name=st.sampled_from(_FIELDS), value=_any_value)
def test_config_of_any_value_is_built_or_a_value_error_never_another_exception(name, value):
    try:
        config = StudyConfig(**{name: value})
    except ValueError as exc:
        assert "\n" not in str(exc)
    else:
        json.dumps(config.as_dict(), allow_nan=False)  # a valid config is valid JSON


def test_cli_out_that_is_a_file_is_one_line(tmp_path):
    from click.testing import CliRunner

    from vsrc.cli import main

    out = tmp_path / "a-file"
    out.write_text("not a directory")
    result = CliRunner().invoke(main, ["study", "simulate", "--subjects", "1", "--methods", "C,R3",
                                       "--worlds", "hallway-1", "--out", str(out)])  # fmt: skip
    assert result.exit_code in (1, 2) and isinstance(result.exception, SystemExit)
    assert "a-file" in result.output and "Traceback" not in result.output
    assert out.read_text() == "not a directory"
