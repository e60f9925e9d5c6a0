"""Test-session set-up shared by every test module.

With pytest-xdist (``make check``, ``make test``: ``-n auto``) the controller process
compiles the kernels every trial uses before it starts the workers, when numba's cache
is cold (a fresh clone, CI). numba adds an entry to a function's cache index without a
lock, so two workers compiling different signatures of one function at the same instant
can leave an index entry that names the other's code; one process compiling first
leaves the workers only to load (docs/develop.md, "Tests").
"""

from __future__ import annotations

import os


def _warm_kernels() -> None:
    """Compile (or load) the engine's loop and the controllers' entries: one short trial
    on each path, with a law and a baseline, a map and a scan."""
    import numpy as np

    from vsrc import make_controller
    from vsrc.engine import run_trial
    from vsrc.pilots import ReplayPilot, make_pilot
    from vsrc.sim.lidar import LidarParams

    run_trial("hallway-1", "R3", make_pilot("synthetic"), max_time=0.05)
    run_trial("hallway-1", "R3", make_pilot("synthetic"), max_time=0.05, sensor=LidarParams())
    for method in ("R3", "PX4-CP"):
        run_trial("hallway-1", method, ReplayPilot([(1.0, 0.0)] * 3), max_time=0.05,
                  engine="python")  # fmt: skip
        scan = np.array([[1.0, 0.0], [1.0, 0.5]])
        make_controller(method).step((1.0, 0.0), (0.0, 0.0), (0.0, 0.0), scan)


def pytest_configure(config) -> None:
    workers = getattr(config.option, "numprocesses", None)
    if hasattr(config, "workerinput") or not workers or os.environ.get("VSRC_NO_WARM_UP"):
        return  # a worker, a serial run, or asked not to
    from vsrc.engine.loop import kernels_cached

    if not kernels_cached():
        print("compiling the kernels once before the workers start (a cold numba cache)…")
        _warm_kernels()
