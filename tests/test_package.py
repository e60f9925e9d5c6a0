"""Package-level contracts: the public API, and a core that needs no GUI packages."""

import subprocess
import sys

import vsrc


def test_public_api():
    for name in ("Params", "command", "evaluate", "RateController", "Command", "METHODS"):
        assert hasattr(vsrc, name), name
    assert vsrc.METHODS == ("C", "H", "R1", "R2", "R3")
    assert vsrc.load_world("hallway-1").name == "hallway-1"
    assert vsrc.run_trial.__module__ == "vsrc.engine.trial"


def test_import_vsrc_loads_only_the_core():
    """A control loop's ``import vsrc`` does not pull in pandas (the simulator does)."""
    code = (
        "import sys, vsrc; vsrc.command('R3', (1, 0), (0, 0), (0, 0));"
        "print('pandas' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_core_and_sim_import_without_matplotlib_or_pygame():
    """``import vsrc`` (and vsrc.core, vsrc.sim) loads neither matplotlib nor pygame."""
    code = (
        "import sys, vsrc, vsrc.core, vsrc.sim, vsrc.engine.trial, vsrc.pilots;"
        "bad = [m for m in ('matplotlib', 'pygame') if m in sys.modules];"
        "print(','.join(bad))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
