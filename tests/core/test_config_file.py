"""Reading a ``--config`` file (vsrc.core.config_file): what is not a configuration file
is refused in one line, before it is read or without being read whole (issue 26)."""

from __future__ import annotations

import contextlib
import os
import threading

import pytest

from vsrc.core.config_file import ConfigError, read_config

DEADLINE = 10.0  # [s] a refusal takes milliseconds; a read of /dev/zero or a FIFO, forever


def _refusal(path) -> ConfigError:
    """The ConfigError of ``read_config(path)``, read in a thread that must end within
    DEADLINE (the test fails instead of hanging)."""
    found: list[BaseException] = []

    def read():
        try:
            read_config(path)
        except BaseException as exc:  # noqa: BLE001 - handed to the test
            found.append(exc)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    reader.join(DEADLINE)
    assert not reader.is_alive(), f"read_config({path}) still reading after {DEADLINE} s"
    assert found and isinstance(found[0], ConfigError), found
    return found[0]


def _release(fifo) -> None:
    """Open the FIFO for writing (non-blocking) so that a reader stuck in open() ends."""
    with contextlib.suppress(OSError):
        os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="needs /dev/zero")
def test_a_device_is_refused_before_it_is_read():
    """/dev/zero's st_size is 0: the old guard let it through and read 2.3 GB."""
    error = _refusal("/dev/zero")
    assert str(error) == (
        "/dev/zero: not a regular file (a character device); not a configuration file"
    )


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_a_fifo_is_refused_without_blocking_on_open(tmp_path):
    fifo = tmp_path / "run.toml"
    os.mkfifo(fifo)
    try:
        error = _refusal(fifo)
    finally:
        _release(fifo)
    assert str(error) == f"{fifo}: not a regular file (a FIFO); not a configuration file"


def test_a_directory_is_refused_in_one_line(tmp_path):
    assert "not a regular file (a directory)" in str(_refusal(tmp_path))


def test_the_read_is_bounded_whatever_st_size_says(tmp_path, monkeypatch):
    """A regular file whose st_size under-reports (as /proc's files do: 0) is still
    refused past 1 MiB: at most 1 MiB + 1 byte is read."""
    path = tmp_path / "run.toml"
    path.write_text("# " + "x" * (1 << 20) + "\n[params]\nS_c = 2.0\n")
    real_stat = os.stat

    def lying_stat(*args, **kwargs):
        st = real_stat(*args, **kwargs)
        return os.stat_result((*st[:6], 0, *st[7:10]))  # st_size = 0

    monkeypatch.setattr(os, "stat", lying_stat)
    assert os.stat(path).st_size == 0
    assert "larger than 1048576 bytes" in str(_refusal(path))


@pytest.mark.parametrize(
    ("text", "where"),
    [
        ("[params]\nS_c = " + "9" * 400 + "\n", "[params].S_c"),
        ("[controller]\nscale_rate = -" + "9" * 400 + "\n", "[controller].scale_rate"),
    ],
)
def test_an_integer_beyond_a_float_is_out_of_range_naming_the_field(tmp_path, text, where):
    path = tmp_path / "run.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as error:
        read_config(path)
    assert str(error.value).startswith(f"{path}: {where}: out of range: an integer of 400 digits")
    assert "\n" not in str(error.value)


def test_an_integer_too_long_to_convert_is_out_of_range(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text("[params]\nS_c = " + "9" * 5000 + "\n")  # past Python's 4300 digits
    with pytest.raises(ConfigError, match="a value out of range: an integer of over 4300 digits"):
        read_config(path)


@pytest.mark.parametrize(
    "value",
    ["[" * 2000 + "]" * 2000, "{a = " * 2000 + "1" + "}" * 2000],
    ids=["arrays", "inline tables"],
)
def test_deep_nesting_is_one_line(tmp_path, value):
    """tomllib recurses per level of nesting: 2,000 levels are a RecursionError (a
    2,999-line traceback before), now one line."""
    path = tmp_path / "run.toml"
    path.write_text(f"[params]\nS_c = {value}\n")
    with pytest.raises(ConfigError) as error:
        read_config(path)
    assert str(error.value) == (
        f"{path}: nested too deeply (arrays or inline tables inside each other); "
        "not a configuration file"
    )


def test_a_deep_value_that_parses_is_shown_cut_short(tmp_path):
    """Dotted keys nest without recursion in tomllib (5,000 tables deep); the message
    showing the value must not recurse through it either."""
    path = tmp_path / "run.toml"
    path.write_text("[params]\nS_c." + "a." * 5000 + "b = 1\n")
    with pytest.raises(ConfigError) as error:
        read_config(path)
    shown = "{'a': {'a': {'a': {...}}}}"
    assert str(error.value) == f"{path}: [params].S_c: must be a number, got {shown}"


def test_the_controller_from_a_device_is_the_same_one_line():
    from vsrc import RateController

    if not os.path.exists("/dev/zero"):
        pytest.skip("needs /dev/zero")
    with pytest.raises(ConfigError, match="not a regular file"):
        RateController.from_config("/dev/zero", "R3")


def test_value_text_is_short_for_any_value():
    from vsrc.core.config_file import value_text

    assert value_text(10**399) == "an integer of 400 digits"
    assert value_text(-(10**50)) == "an integer of 51 digits"
    assert value_text("x" * 100).startswith("'xxx") and len(value_text("x" * 100)) < 50
    assert value_text(2.5) == "2.5" and value_text(float("nan")) == "nan"
