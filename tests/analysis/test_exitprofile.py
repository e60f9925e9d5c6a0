"""The exit profile: σ = |V| / |V_H| per tick, the last leg's s, and the binned medians."""

import numpy as np
import pandas as pd
import pytest

from vsrc import Params, command
from vsrc.analysis import exitprofile
from vsrc.analysis.exitprofile import (
    DEFAULT_BINS,
    PROFILE_COLUMNS,
    binned_profile,
    exit_axis,
    exit_profile,
    risk_scale,
    target_span,
)
from vsrc.sim.metrics import overshoot
from vsrc.sim.world import load_world

# --- risk_scale --------------------------------------------------------------------------------


@pytest.mark.parametrize("params", [Params(), Params(S_c=3.0, P_c=0.3)], ids=["table-I", "other"])
def test_risk_scale_of_a_scaled_h_command_is_the_scale(params):
    """cmd = c·V_H with vsrc.command("H", …) (H's law exactly) gives σ = c; sticks outside
    [-1, 1] are clipped as the law clips them; |V_H| < 0.05 m/s gives NaN."""
    rng = np.random.default_rng(7)
    stick = rng.uniform(-1.4, 1.4, size=(300, 2))
    stick[:20] *= 0.02  # near the centre
    v_h = np.array([command("H", p, (0, 0), (0, 0), params=params) for p in stick])
    c = rng.uniform(0.0, 1.3, size=len(stick))
    sigma = risk_scale(stick, c[:, None] * v_h, params)
    meaningful = np.linalg.norm(v_h, axis=1) >= 0.05
    assert 0 < (~meaningful).sum() < 40  # both cases occur
    assert sigma[meaningful] == pytest.approx(c[meaningful], rel=1e-9, abs=1e-12)
    assert np.isnan(sigma[~meaningful]).all()


def test_risk_scale_of_c_is_against_c_own_law():
    """C has no human scale: its risk-free command is S_c·P, so C's own command gives σ = 1
    at every deflection (against H's V_H it would be 1/S_h > 1 below P_c)."""
    stick = np.array([[0.1, 0.05], [0.3, -0.2], [1.0, 0.0], [0.0, 0.008]])
    cmd = np.array([command("C", p, (0, 0), (0, 0)) for p in stick])
    sigma = risk_scale(stick, cmd, method="C")
    assert sigma[:3] == pytest.approx([1.0, 1.0, 1.0])
    assert np.isnan(sigma[3])  # |V_0| = 0.04 m/s, below MIN_HUMAN_SPEED
    assert risk_scale(stick[:1], cmd[:1])[0] == pytest.approx(0.5 / np.hypot(0.1, 0.05))


def test_risk_scale_threshold_and_defaults_by_hand():
    """Table I (S_c = 5, P_c = 0.5): |V_H| = 5·min(1, 2|P|)·|P|; 0.05 m/s at |P| = 0.0707."""
    stick = [[0.05, 0.0], [0.1, 0.0], [0.0, -1.0]]  # |V_H| = 0.025, 0.1, 5 m/s
    cmd = [[0.01, 0.0], [0.05, 0.0], [0.0, -1.0]]
    sigma = risk_scale(stick, cmd)
    assert np.isnan(sigma[0])
    assert sigma[1:].tolist() == pytest.approx([0.5, 0.2])


def test_risk_scale_says_which_shape_is_wrong():
    with pytest.raises(ValueError, match=r"stick must have shape \(\.\.\., 2\), got shape \(3,\)"):
        risk_scale([1.0, 0.0, 0.0], [1.0, 0.0])
    with pytest.raises(ValueError, match="stick and cmd must have matching shapes"):
        risk_scale(np.zeros((3, 2)), np.zeros((4, 2)))


# --- exit_profile ------------------------------------------------------------------------------


def _hand_log() -> pd.DataFrame:
    """hallway-1: exit [[17, 7.5], [17, 6.5]], last target (18, 7), 4 targets. Two rows on
    the way to target 2 (left out), then five on y = 7 on the way to target 3."""
    x = [10.0, 12.0, 16.0, 16.5, 17.0, 17.5, 18.0]
    n = len(x)
    return pd.DataFrame({
        "t": np.arange(n) * 0.01,
        "x": x,
        "y": [9.0, 9.0, 7.0, 7.0, 7.0, 7.0, 7.0],
        "vx": [1.0] * 2 + [3.0] * 5,
        "vy": [0.0] * 2 + [4.0] * 5,  # speed 5 m/s on the last leg
        "stick_x": [1.0] * 6 + [0.0],  # last row: stick centred, σ undefined
        "stick_y": [0.0] * 4 + [1.5, 0.0, 0.0],  # row 5: y beyond the stop, clipped to 1
        "cmd_x": [5.0, 5.0, 1.0, 2.5, 5.0, 5.0, 0.0],  # |V_H| = 5 m/s at full stick
        "cmd_y": [0.0] * n,
        "target": [2, 2, 3, 3, 3, 3, 3],
        "contact": [False] * n,
    })  # fmt: skip


def test_exit_profile_of_a_hand_made_log_in_hallway_1():
    """s = x − 17 on y = 7; σ = |cmd| / |V_H| (5, or 5·√2 on the clipped diagonal);
    speed |(3, 4)| = 5; stick |P| with each axis clipped; only target 3's rows."""
    profile = exit_profile(_hand_log(), load_world("hallway-1"))
    assert list(profile.columns) == ["s", "sigma", "speed", "stick"]
    assert profile["s"].tolist() == pytest.approx([-1.0, -0.5, 0.0, 0.5, 1.0])
    assert profile["sigma"].iloc[:4].tolist() == pytest.approx([0.2, 0.5, 1.0 / np.sqrt(2), 1.0])
    assert np.isnan(profile["sigma"].iloc[4])
    assert profile["speed"].tolist() == pytest.approx([5.0] * 5)
    assert profile["stick"].tolist() == pytest.approx([1.0, 1.0, np.sqrt(2), 1.0, 0.0])


def test_exit_profile_uses_the_study_params():
    """With S_c = 2.5 m/s the same command is twice H's share."""
    profile = exit_profile(_hand_log(), load_world("hallway-1"), Params(S_c=2.5))
    assert profile["sigma"].iloc[:2].tolist() == pytest.approx([0.4, 1.0])


@pytest.mark.parametrize("column", ["cmd_y", "target", "vx"])
def test_exit_profile_names_a_missing_column(column):
    with pytest.raises(ValueError, match=f"log is missing column\\(s\\) {column} "):
        exit_profile(_hand_log().drop(columns=column), load_world("hallway-1"))
    assert column in PROFILE_COLUMNS


def test_s_uses_the_same_direction_as_overshoot():
    """A straight path along ê through the exit of a slanted world to 2 m past it: its
    overshoot (vsrc.sim.metrics) is max s minus the far edge of the target's span."""
    world = load_world("hallway-3")
    m, e = exit_axis(world)
    assert np.linalg.norm(e) == pytest.approx(1.0)
    s = np.linspace(-1.0, 2.0, 301)
    path = m + s[:, None] * e
    lo, hi = target_span(world)
    assert (lo + hi) / 2 == pytest.approx(1.0)  # every built-in target is 1 m past the exit
    assert hi - lo == pytest.approx(2 * world.targets[-1].radius)
    assert overshoot(path, world) == pytest.approx(2.0 - hi)
    n = len(s)
    log = pd.DataFrame({"x": path[:, 0], "y": path[:, 1], "vx": 0.0, "vy": 0.0,
                        "stick_x": 0.0, "stick_y": 0.0, "cmd_x": 0.0, "cmd_y": 0.0,
                        "target": np.full(n, len(world.targets) - 1)})  # fmt: skip
    assert exit_profile(log, world)["s"].to_numpy() == pytest.approx(s)


# --- binned_profile ----------------------------------------------------------------------------


def test_binned_profile_medians_quartiles_and_counts_by_hand():
    """Two trials, bins [0, 1) and [1, 2) (and an empty [2, 3)); NaN σ and ticks outside
    the bins are left out; quartiles by linear interpolation (numpy's default)."""
    a = pd.DataFrame({"s": [-0.5, 0.1, 0.4, 0.9, 1.5],
                      "sigma": [9.0, 0.2, 0.4, np.nan, 1.0],
                      "speed": [9.0, 1.0, 2.0, 3.0, 4.0]})  # fmt: skip
    b = pd.DataFrame({"s": [0.5, 3.5], "sigma": [0.6, 9.0], "speed": [5.0, 9.0]})
    p = binned_profile([a, b], bins=[0.0, 1.0, 2.0, 3.0])
    assert p.s.tolist() == [0.5, 1.5, 2.5]
    # bin 0: σ {0.2, 0.4, 0.6} (NaN left out), speed {1, 2, 3, 5}
    assert p.sigma_median[:2].tolist() == pytest.approx([0.4, 1.0])
    assert p.sigma_q1[0] == pytest.approx(0.3) and p.sigma_q3[0] == pytest.approx(0.5)
    assert p.speed_median[:2].tolist() == pytest.approx([2.5, 4.0])
    assert p.speed_q1[0] == pytest.approx(1.75) and p.speed_q3[0] == pytest.approx(3.5)
    assert p.n.tolist() == [4, 1, 0] and p.n_sigma.tolist() == [3, 1, 0]
    assert p.n_trials.tolist() == [2, 1, 0] and p.trials == 2
    assert np.isnan(p.sigma_median[2]) and np.isnan(p.speed_q3[2])
    d = p.to_dict()
    assert d["sigma_median"][2] is None and d["n"] == [4, 1, 0]
    assert {"s", "sigma_median", "sigma_q1", "sigma_q3", "speed_median", "n"} <= set(d)
    assert np.isnan(p.stick_median).all() and d["stick_median"] == [None] * 3  # no stick column


def test_binned_profile_pools_the_stick_like_the_speed():
    """A frame with ``stick`` and one without: the bins hold only the ticks that have it."""
    a = pd.DataFrame({"s": [0.1, 0.2, 0.3, 1.5], "sigma": 1.0, "speed": 1.0,
                      "stick": [0.2, 0.6, 1.0, 1.4]})  # fmt: skip
    b = pd.DataFrame({"s": [0.5], "sigma": 1.0, "speed": 1.0})
    p = binned_profile([a, b], bins=[0.0, 1.0, 2.0])
    assert p.stick_median.tolist() == pytest.approx([0.6, 1.4])
    assert p.stick_q1[0] == pytest.approx(0.4) and p.stick_q3[0] == pytest.approx(0.8)
    assert p.n.tolist() == [4, 1]  # b's tick counts in n, not in the stick's quartiles
    assert p.to_dict()["stick_q3"] == pytest.approx([0.8, 1.4])


def test_binned_profile_defaults_and_empty_input():
    """Default bins: every 0.25 m from −3 to 1.5 m; no trials: NaN medians, zero counts."""
    assert DEFAULT_BINS.tolist() == pytest.approx(np.arange(-3.0, 1.51, 0.25).tolist())
    p = binned_profile([])
    assert len(p.s) == 18 and p.s[0] == pytest.approx(-2.875)
    assert np.isnan(p.sigma_median).all() and p.n.sum() == 0 and p.trials == 0


def test_binned_profile_rejects_bad_bins_and_frames():
    with pytest.raises(ValueError, match="bins must be at least two increasing edges"):
        binned_profile([], bins=[1.0, 0.0])
    with pytest.raises(ValueError, match=r"profiles\[0\] is missing column\(s\) speed"):
        binned_profile([pd.DataFrame({"s": [0.0], "sigma": [1.0]})])


def test_doctests_of_the_exitprofile_module_run():
    import doctest

    assert doctest.testmod(exitprofile, raise_on_error=False).failed == 0


def test_what_the_laws_do_along_hallway_1s_exit():
    """docs/method.md §5.6: on the centreline at 4 m/s, stick full forward, R1 stays low
    and rises past the exit, R2 leaves the whole push in the last metre of the hallway and
    drops to R1's level past the exit, R3 leaves (nearly) all of it throughout."""
    import vsrc
    from vsrc.sim.sensors import sample_walls

    world = load_world("hallway-1")
    walls = sample_walls(world)

    def share(method, s):
        v = vsrc.command(method, stick=(1.0, 0.0), position=(17.0 + s, 7.0), velocity=(4.0, 0.0),
                         obstacles=walls)  # fmt: skip
        return float(v[0]) / 5.0

    table = {m: [share(m, s) for s in (-4.0, -2.0, -0.5, 0.25, 1.0)] for m in ("R1", "R2", "R3")}
    r1, r2, r3 = table["R1"], table["R2"], table["R3"]
    assert r1 == pytest.approx([0.070, 0.070, 0.070, 0.083, 0.213], abs=0.002)
    assert r2 == pytest.approx([0.302, 0.767, 1.0, 0.081, 0.247], abs=0.002)
    assert r3[:4] == pytest.approx([1.0] * 4) and 0.9 < r3[4] <= 1.0
    assert r2[3] < 0.1 * r2[2]  # the drop at the exit: R2 brakes a robot leaving the hallway
