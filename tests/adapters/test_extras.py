"""The core stays importable without the adapters' extras, a command whose extra is
missing says which one to install, and `import vsrc` does not load gymnasium."""

from __future__ import annotations

import subprocess
import sys

import pytest

BLOCK = """
import sys
for name in ("pymavlink", "pymavlink.mavutil", "rosbags", "rosbags.rosbag2", "gymnasium"):
    sys.modules[name] = None  # any import of them raises ImportError
"""


def run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)  # fmt: skip


def test_core_and_sim_import_without_the_extras():
    res = run(BLOCK + "import vsrc, vsrc.core, vsrc.sim, vsrc.cli, vsrc.adapters\n"
              "import vsrc.adapters.bag, vsrc.adapters.bag_example\nprint('ok')")  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "ok"


def test_import_vsrc_does_not_import_gymnasium():
    res = run("import sys, vsrc\nprint('gymnasium' in sys.modules)")
    assert res.stdout.strip() == "False", res.stderr


@pytest.mark.slow
def test_missing_extra_is_one_line_naming_the_extra():
    code = BLOCK + (
        "from vsrc.cli import main\nimport sys\nsys.argv = ['vsrc'] + sys.argv[1:]\nmain()\n"
    )
    for args, extra in (
        (["mavlink", "--connect", "udpin:127.0.0.1:0", "--duration", "0.1"], "mavlink"),
        (["mavlink-sim", "--listen", "udpin:127.0.0.1:0", "--duration", "0.1"], "mavlink"),
        (["bag", "filter", "in", "--out", "out"], "ros"),
        (["bag", "example", "--out", "out"], "ros"),
    ):
        res = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                             timeout=120)  # fmt: skip
        assert res.returncode == 1
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and f"pip install 'vsrc[{extra}]'" in lines[0], res.stderr
