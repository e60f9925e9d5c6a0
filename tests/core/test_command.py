"""Command: a snapshot of the kernel's output whose arrays are built on first read."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from vsrc import Command, RateController, evaluate
from vsrc.core.law import N_OUT, OUT
from vsrc.core.status import Status

Q = np.array([(0.3, 0.0), (0.3, 0.3), (1.0, -0.4)])
ARGS = ((-0.6, 0.2), (0.0, 0.0), (0.5, 0.1))


def _fields(cmd: Command) -> dict:
    return {
        "velocity": cmd.velocity.tolist(),
        "scale": (cmd.scale_x, cmd.scale_y),
        "risk": (cmd.risk, cmd.risk_x, cmd.risk_y),
        "axes": (cmd.x_axis.tolist(), cmd.y_axis.tolist()),
        "q": None if cmd.riskiest_point is None else cmd.riskiest_point.tolist(),
        "status": cmd.status,
        "limit": cmd.limit,
        "detail": cmd.detail,
    }


@pytest.mark.parametrize("method", ["C", "H", "R1", "R2", "R3", "R3-RL"])
def test_step_gives_the_output_vector_as_a_command(method):
    ctl = RateController(method)
    out = np.empty(N_OUT)
    twin = RateController(method)
    for k in range(3):
        cmd = ctl.step(*ARGS, Q, t=0.01 * k)
        status = twin.step_into(out, *ARGS, Q, t=0.01 * k)
        assert _fields(cmd) == _fields(Command.from_kernel(out, status))
        assert cmd.velocity.tolist() == out[OUT.VX : OUT.VY + 1].tolist()
        assert type(cmd.scale_x) is float and type(cmd.risk) is float
        assert cmd.velocity.dtype == np.float64 and cmd.velocity.shape == (2,)
    if method in ("R2", "R3"):
        ref = evaluate(method, *ARGS, Q)
        assert _fields(RateController(method).step(*ARGS, Q)) == _fields(ref)


def test_a_command_is_a_snapshot_and_its_arrays_are_kept():
    out = np.arange(N_OUT, dtype=np.float64)
    out[OUT.HAS_RISKIEST_POINT] = 1.0
    cmd = Command.from_kernel(out, Status.OK)
    out[:] = -1.0  # the caller reuses its vector: the command is unchanged
    assert cmd.velocity.tolist() == [0.0, 1.0]
    assert cmd.riskiest_point.tolist() == [OUT.RISKIEST_POINT, OUT.RISKIEST_POINT + 1.0]
    assert cmd.velocity is cmd.velocity  # built once, then kept
    cmd.velocity[0] = 9.0  # an in-place change stays, as on the dataclass
    assert cmd.velocity[0] == 9.0
    cmd.risk = 0.5
    cmd.velocity = np.array([1.0, 2.0])
    cmd.riskiest_point = None
    assert cmd.risk == 0.5 and cmd.velocity.tolist() == [1.0, 2.0]
    assert cmd.riskiest_point is None
    none = Command.from_kernel(np.zeros(N_OUT))
    assert none.riskiest_point is None and none.ok and none.message == "ok"


def test_the_constructor_and_repr_are_the_dataclasss():
    cmd = Command(
        velocity=np.array([1.0, 0.0]),
        scale_x=0.2,
        scale_y=1.0,
        risk=0.8,
        risk_x=0.8,
        risk_y=0.0,
        x_axis=np.array([1.0, 0.0]),
        y_axis=np.array([0.0, 1.0]),
        riskiest_point=None,
        status=Status.INVALID_INPUT,
        detail="stick must be finite",
    )
    assert cmd.scale_x == 0.2 and cmd.limit == 1.0 and not cmd.ok
    assert cmd.message == "invalid-input: stick must be finite"
    text = repr(cmd)
    assert text.startswith("Command(velocity=array([1., 0.]), scale_x=0.2, scale_y=1.0")
    assert "riskiest_point=None" in text and "detail='stick must be finite'" in text
    assert cmd != Command.from_kernel(np.zeros(N_OUT))  # identity equality (eq=False)
    back = pickle.loads(pickle.dumps(RateController("R3").step(*ARGS, Q)))
    assert _fields(back) == _fields(RateController("R3").step(*ARGS, Q))


def test_copies_are_independent_commands():
    import copy

    cmd = RateController("R3").step(*ARGS, Q)
    for twin in (copy.copy(cmd), copy.deepcopy(cmd)):
        assert _fields(twin) == _fields(cmd) and twin is not cmd
