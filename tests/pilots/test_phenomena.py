"""Each error-making trait of the synthetic pilot, shown by the behaviour it causes.

The traits of docs/pilot.md §6 (risk acceptance, windup at the stop, the slow adaptive
process, practice, lapses, trial-to-trial variation, the lapse guard near a target, the
response judged in steady motion, the slow process as a mapping over the stick, the
surprise push) are all neutral at 0, where the model is the careful one of before; each
test turns one on and shows its effect.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vsrc.engine.trial import run_trial
from vsrc.pilots import SyntheticPilot, draw_population
from vsrc.pilots import _kernel as K
from vsrc.pilots.base import Observation
from vsrc.pilots.params import PilotParams
from vsrc.sim.world import Target, World


def _fly(params: PilotParams, method: str, seeds, world="hallway-1", pilot=None, **kw):
    pilot = SyntheticPilot(params) if pilot is None else pilot
    return [run_trial(world, method, pilot, seed=s, max_time=90, **kw) for s in seeds]


def test_every_new_trait_is_neutral_at_its_default():
    """With the new fields at their defaults the pilot is the careful model: the same
    trial, to the bit, as a pilot whose new fields are set to the same neutral values."""
    p = PilotParams()
    assert (p.risk_acceptance, p.windup, p.slow_gain, p.practice, p.lapse_rate,
            p.trial_jitter, p.lapse_guard, p.judge_accel,
            p.slow_locality, p.surprise_gain) == (0, 0, 0, 0, 0, 0, 0, 0, 0, 0)  # fmt: skip
    a = _fly(p, "R3", [3])[0]
    b = _fly(replace(p, slow_memory=7.0, practice_exponent=2.0, lapse_duration=1.0,
                     lapse_guard=3.0, surprise_memory=0.3, surprise_threshold=1.0),
             "R3", [3])[0]  # fmt: skip
    assert np.array_equal(a.columns["x"], b.columns["x"])


def test_risk_acceptance_flies_closer_to_the_walls_and_faster():
    """A pilot who gives up clearance flies the hallway faster and closer to the walls
    (the speed-accuracy trade-off)."""
    seeds = range(6)
    careful = _fly(PilotParams(), "C", seeds)
    bold = _fly(PilotParams(risk_acceptance=0.3), "C", seeds)
    clear = lambda trials: min(float(np.min(t.columns["clearance"])) for t in trials)  # noqa: E731
    assert clear(bold) < clear(careful) - 0.03
    assert np.mean([t.metrics.t_trial for t in bold]) < np.mean(
        [t.metrics.t_trial for t in careful]
    )


def test_windup_learns_the_low_gain_at_the_stop_and_surges_at_the_exit():
    """Under R1 the stick sits at its stop in the hallway. With windup the pilot learns
    how little a full stick gives; its gain is higher when it leaves the hallway and the
    robot runs faster past the exit (the paper's exit surge)."""
    base = PilotParams(correction_gain=3.0)
    seeds = range(4)
    peak = {}
    for w in (0.0, 1.0):
        speeds = []
        for t in _fly(replace(base, windup=w), "R1", seeds):
            x = t.columns["x"]
            v = np.hypot(t.columns["vx"], t.columns["vy"])
            speeds.append(float(v[x > 17.0].max()))  # past the exit of hallway-1 (x = 17 m)
        peak[w] = np.mean(speeds)
    assert peak[1.0] > peak[0.0] + 0.1


def test_the_slow_process_carries_what_was_learned_into_the_next_trial():
    """After a block of R1 (the robot slower than expected) the slow process holds a
    positive share of the gain; the next trial starts with it (transfer), and a new
    session starts afresh. Without a slow process nothing carries over."""
    p = PilotParams(slow_gain=0.2)
    pilot = SyntheticPilot(p)
    _fly(p, "R1", [0], pilot=pilot)
    carried = float(pilot.state.f[K.SLOW])
    assert carried > 0.05
    run_trial("hallway-1", "C", pilot, seed=1, max_time=0.02)
    assert pilot.trials_flown == 2
    # it began the second trial with what the first left (then went on learning)
    pilot.reset(pilot._world, np.random.default_rng(0))
    assert pilot.state.f[K.GAIN] == pytest.approx(1.0 + pilot.state.f[K.SLOW])
    pilot.new_session()
    pilot.reset(pilot._world, np.random.default_rng(0))
    assert pilot.state.f[K.SLOW] == 0.0 and pilot.trials_flown == 1
    none = SyntheticPilot(PilotParams())
    _fly(PilotParams(), "R1", [0], pilot=none)
    assert none.state.f[K.SLOW] == 0.0


def test_the_order_of_blocks_matters_with_a_slow_process():
    """Transfer makes order effects: C flown after an R1 block differs from C flown
    first, for the same trial seed (without a slow process it does not)."""
    for slow_gain, differs in ((0.3, True), (0.0, False)):
        p = PilotParams(slow_gain=slow_gain)
        fresh = _fly(p, "C", [7])[0]
        after = SyntheticPilot(p)
        _fly(p, "R1", [0], pilot=after)
        # same practice level on both: only the carried adaptation differs
        later = run_trial("hallway-1", "C", after, seed=7, max_time=90)
        same = np.array_equal(fresh.columns["x"], later.columns["x"])
        assert same is not differs


def test_practice_follows_a_power_law_over_a_session():
    """Trial n of a session flies at 1 − practice·n^(−exponent) of the practised
    speed, so times fall fast at first, then slowly (Newell & Rosenbloom 1981)."""
    p = PilotParams(practice=0.3, practice_exponent=0.5)
    pilot = SyntheticPilot(p)
    styles = []
    for n in range(1, 9):
        run_trial("hallway-1", "C", pilot, seed=n, max_time=0.02)
        styles.append(float(pilot.state.c[K.C_STYLE]))
    expected = [1 - 0.3 * n**-0.5 for n in range(1, 9)]
    assert styles == pytest.approx(expected, rel=1e-12)
    times = [t.metrics.t_trial for t in _fly(p, "C", range(6))]
    assert times[0] > times[-1] > 0  # one session: the first trial is the slowest


def test_lapses_hold_the_stick_for_their_duration_at_their_rate():
    """During a lapse the stick does not move; lapses start at about ``lapse_rate``."""
    p = PilotParams(lapse_rate=1.0, lapse_duration=0.3)
    holds, seconds = 0, 0.0
    for t in _fly(p, "C", range(4)):
        s = np.column_stack([t.columns["stick_x"], t.columns["stick_y"]])
        same = np.all(s[1:] == s[:-1], axis=1) & np.any(s[1:] != 0, axis=1)
        # runs of identical, non-zero sticks at least 25 ticks long: lapses
        runs, n = [], 0
        for flag in same:
            n = n + 1 if flag else 0
            if n == 25:
                runs.append(1)
        holds += len(runs)
        seconds += t.duration
    rate = holds / seconds
    assert 0.5 < rate < 1.5  # Poisson with 1/s over ~60 s of flight
    none = _fly(PilotParams(), "C", [0])[0]
    s = np.column_stack([none.columns["stick_x"], none.columns["stick_y"]])
    assert not np.any(np.all(s[1:26] == s[:25], axis=1) & np.any(s[1:26] != 0, axis=1))


def _lapse_starts(trial):
    """Ticks at which a run of 25 or more identical, non-zero sticks (a lapse) begins."""
    s = np.column_stack([trial.columns["stick_x"], trial.columns["stick_y"]])
    same = np.all(s[1:] == s[:-1], axis=1) & np.any(s[1:] != 0, axis=1)
    starts, n = [], 0
    for k, flag in enumerate(same):
        n = n + 1 if flag else 0
        if n == 25:
            starts.append(k - 24)
    return starts


def test_no_lapse_starts_near_the_target_within_the_guard():
    """With ``lapse_guard`` no lapse begins while the target is nearer than the guard
    (the terminal phase holds the attention); farther away lapses go on as before."""
    from vsrc.sim.world import load_world

    centers = np.array([t.center for t in load_world("hallway-1").targets])

    def start_distances(guard):
        out = []
        for t in _fly(PilotParams(lapse_rate=2.0, lapse_duration=0.3, lapse_guard=guard),
                      "C", range(4)):  # fmt: skip
            xy = np.column_stack([t.columns["x"], t.columns["y"]])
            target = np.minimum(np.asarray(t.columns["target"], dtype=int), len(centers) - 1)
            for k in _lapse_starts(t):
                out.append(float(np.hypot(*(xy[k] - centers[target[k]]))))
        return np.array(out)

    free, guarded = start_distances(0.0), start_distances(1.0)
    assert np.sum(free < 0.6) >= 5  # without the guard, lapses start near the targets
    assert len(guarded) >= 10  # and with it, still elsewhere
    # believed and true distance differ by the perceptual error (a few cm) and the
    # robot's motion over the delay: none starts well inside the guard
    assert np.all(guarded > 0.6)


class _Recorder(SyntheticPilot):
    """A synthetic pilot that keeps its gain and its expected velocity after each tick."""

    def act(self, obs):
        out = super().act(obs)
        self.trace.append((self.state.f[K.GAIN], self.state.f[K.MVX], self.state.f[K.MVY]))
        return out


def _judged_ticks(params: PilotParams, method="R1"):
    """Per tick of one trial: the expectation's acceleration the pilot read (its
    expected velocity a delay ago, differenced) and whether the gain moved other than
    by relaxing toward 1 (that is, the response was judged)."""
    pilot = _Recorder(params)
    pilot.trace = []
    run_trial("hallway-1", method, pilot, seed=0, max_time=40, engine="python")
    g, mvx, mvy = np.array(pilot.trace).T
    n = int(round(params.delay / K.DT))
    leak = K.DT / params.correction_memory
    k = np.arange(n + 2, len(g))
    accel = np.hypot(mvx[k - n] - mvx[k - n - 1], mvy[k - n] - mvy[k - n - 1]) / K.DT
    relaxed = g[k - 1] + (1.0 - g[k - 1]) * leak
    judged = (np.abs(g[k] - relaxed) > 1e-12) & (g[k] != 1.0)  # (1.0: a reset by an escape)
    return accel, judged


def test_judge_accel_judges_the_response_only_in_steady_motion():
    """With ``judge_accel`` the gain learns only on ticks whose expected velocity (a
    delay ago) accelerated no faster than it; without it, also in the transients."""
    base = PilotParams(correction_gain=3.0)
    accel, judged = _judged_ticks(replace(base, judge_accel=3.0))
    assert judged.sum() > 100  # it still learns, in steady motion
    assert not np.any(judged & (accel > 3.0 * (1 + 1e-9)))
    accel, judged = _judged_ticks(base)
    assert np.sum(judged & (accel > 3.0)) > 20  # the gate is what keeps them out


def _learned_mapping(params: PilotParams, method: str):
    pilot = SyntheticPilot(params)
    times = [run_trial(f"hallway-{1 + s % 4}", method, pilot, seed=s, max_time=90).metrics.t_trial
             for s in range(8)]  # fmt: skip
    f = pilot.state.f
    u = np.arange(11) / 10
    if params.slow_locality > 0:
        return 1.0 + np.array([K.slow_at(f, x, params.slow_locality) for x in u]), times
    return np.full(11, 1.0 + f[K.SLOW]), times


def test_slow_locality_learns_h_s_stick_to_speed_curve_over_a_block():
    """With a local slow process, a block of H teaches the pilot H's static curve: it
    pushes harder at small deflections (below P_c = 0.5, where H's speed goes with the
    square of the stick) and not at large ones; under C it learns no curve. The scalar
    slow process cannot, and its pilot creeps to H's targets more slowly."""
    mapped = PilotParams(slow_gain=1.0, slow_locality=15.0, judge_accel=2.0, delay=0.35)
    gain, times = _learned_mapping(mapped, "H")
    # H's inverse at the feed-forward deflection u < 0.5 is sqrt(0.5 / u): 2.24 at 0.1
    assert gain[1] > 1.6 and gain[1] > gain[2] > gain[3] > gain[5]
    assert np.all(np.abs(gain[6:] - 1.0) < 0.1)
    c_gain, _ = _learned_mapping(mapped, "C")
    assert np.all(np.abs(c_gain - 1.0) < 0.15)
    _, scalar_times = _learned_mapping(replace(mapped, slow_locality=0.0), "H")
    assert np.mean(times) < np.mean(scalar_times) - 1.0


def test_the_local_kernel_weights_what_is_learned_by_distance():
    """What is taught at one deflection reaches another by the Gaussian kernel."""
    f = np.zeros(K.N_F)
    K._learn_at(f, 0.2, 10.0, 1.0, 0.0)
    nodes = f[K.W0 :]
    assert nodes[2] == pytest.approx(1.0)
    assert nodes[5] == pytest.approx(math.exp(-0.5 * (10.0 * 0.3) ** 2))
    assert K.slow_at(f, 0.2, 10.0) > K.slow_at(f, 0.5, 10.0) > K.slow_at(f, 0.9, 10.0) > 0.0


@pytest.mark.slow
def test_trial_jitter_varies_the_speed_from_trial_to_trial():
    """Each trial draws one log-normal factor of the style with sd trial_jitter."""
    p = PilotParams(trial_jitter=0.1)
    pilot = SyntheticPilot(p)
    styles = []
    for seed in range(200):
        run_trial("hallway-1", "C", pilot, seed=seed, max_time=0.02)
        styles.append(math.log(pilot.state.c[K.C_STYLE]))
    assert 0.08 < np.std(styles) < 0.11  # cut at ±2 sd: a little under 0.1
    assert abs(np.mean(styles)) < 0.02


def test_a_student_t_population_has_heavier_tails():
    """A population with ``tail`` set draws more subjects far from the median."""
    from vsrc.pilots.population import draw_population, load_population

    careful = load_population("careful")
    heavy = replace(careful, tail=3.0)
    rng = np.random.default_rng
    normal = [p.delay for p in draw_population(4000, rng(1), population=careful)]
    t3 = [p.delay for p in draw_population(4000, rng(1), population=heavy)]
    z_n = np.log(np.array(normal) / 0.25) / 0.12
    z_t = np.log(np.array(t3) / 0.25) / 0.12
    assert np.abs(z_n).max() <= 2.0 + 1e-9 < 3.0 < np.abs(z_t).max() <= 3.5 + 1e-9
    iqr = lambda z: np.subtract(*np.percentile(z, [75, 25]))  # noqa: E731
    assert iqr(z_t) == pytest.approx(iqr(z_n), rel=0.1)  # the same middle, longer tails
    assert np.mean(np.abs(z_t) > 2.5) > 0.01


# --- the surprise push ---------------------------------------------------------------------

# A careful pilot without noise, so that the cases below are deterministic.
_QUIET = PilotParams(motor_noise=0.0, tremor=0.0, drift=0.0, position_noise=0.0, speed_weber=0.0)


def _open_world() -> World:
    """A 35 m × 10 m room with one target 25 m straight ahead of the start."""
    return World(name="open", description="", start=[0.0, 0.0],
                 walls=[[[-5, -5], [30, -5], [30, 5], [-5, 5], [-5, -5]]],
                 exit=[[29, -5], [29, 5]], targets=[Target([25.0, 0.0])],
                 route=[[0.0, 0.0], [25.0, 0.0]])  # fmt: skip


def _scripted_slowdown(params: PilotParams, low: float = 0.1, drop=(2.0, 2.5)):
    """Fly the pilot by hand against a point mass whose stick-to-speed scale drops to
    ``low`` during ``drop`` [s] and then recovers: no law, no method, only a plant that
    slows unexpectedly. Per tick: time, stick deflection, speed, LOST."""
    world = _open_world()
    pilot = SyntheticPilot(params)
    pilot.reset(world, np.random.default_rng(0))
    p, v, out = np.zeros(2), np.zeros(2), []
    for k in range(400):
        t = k * K.DT
        (sx, sy), _ = pilot.act(Observation(t, (p[0], p[1]), (v[0], v[1]), 0, world))
        scale = low if drop[0] <= t < drop[1] else 1.0
        dv = 5.0 * scale * np.array([sx, sy]) - v
        n = float(np.hypot(*dv))
        if n > 35.0 * K.DT:  # the robot's acceleration limit, 35 m/s²
            dv *= 35.0 * K.DT / n
        v = v + dv
        p = p + v * K.DT
        out.append((t, math.hypot(sx, sy), float(np.hypot(*v)), pilot.state.f[K.LOST]))
    return np.array(out)


def test_the_surprise_push_holds_the_stick_high_after_an_unexpected_slow_down():
    """The plant's scale drops to a tenth for half a second while the pilot cruises at
    3.5 m/s, then recovers. Without the surprise push the pilot's gain adapts a little
    and the robot surges to 4.9 m/s; with it, the pilot, seeing the robot far short of
    where it believed it was, pushes harder: the stick sits at its stop, the robot
    runs at the 5 m/s the stick allows for longer and covers more ground past the
    recovery. Before the drop the two fly alike to the bit."""
    off = _scripted_slowdown(_QUIET)
    on = _scripted_slowdown(replace(_QUIET, surprise_gain=3.0, surprise_memory=1.0))
    before = off[:, 0] < 2.0
    assert np.array_equal(off[before], on[before])
    assert np.all(off[:, 3] == 0.0)  # off: nothing is counted
    # the shortfall is seen a delay (0.25 s) after the drop began, and it fades after
    t_seen = on[np.argmax(on[:, 3] > 0.0), 0]
    assert 2.2 <= t_seen <= 2.3
    peak = int(np.argmax(on[:, 3]))
    assert on[peak, 3] > 0.5 and on[-1, 3] < 0.6 * on[peak, 3]
    after = (on[:, 0] >= 2.6) & (on[:, 0] < 3.6)
    assert on[after, 1].mean() > off[after, 1].mean() + 0.05  # the stick held higher
    assert np.sum(on[after, 2] > 4.95) > np.sum(off[after, 2] > 4.95) + 30  # longer surge
    assert on[after, 2].sum() > off[after, 2].sum() + 25.0  # > 0.25 m further in 1 s


def test_no_surprise_without_an_unexpected_slow_down():
    """Flown without the drop, the same pilot with the surprise push counts nothing
    and flies as the pilot without it: the plant does what the model expects."""
    calm = replace(_QUIET, surprise_gain=3.0)
    on = _scripted_slowdown(calm, low=1.0)
    off = _scripted_slowdown(_QUIET, low=1.0)
    assert np.all(on[:, 3] == 0.0)
    assert np.array_equal(on[:, :3], off[:, :3])


def _surprise_state(lost=0.0, memory=1.0, threshold=4.0, weber=0.08):
    f = np.zeros(K.N_F)
    f[K.LOST] = lost
    c = np.zeros(K.N_C)
    c[K.C_WEBER] = weber
    c[K.C_SURPRISE_GAIN] = 3.0
    c[K.C_SURPRISE_LEAK] = K.DT / memory
    c[K.C_SURPRISE_Z] = threshold
    return f, c


def test_the_shortfall_is_counted_beyond_the_detection_criterion_hand_worked():
    """The model expected 2 m/s along x; it believed the robot at x = 1.0 m a delay
    (0.25 s) ago and now sees it was at 0.6 m: 0.4 m short. The criterion is 4 sd of
    its own noise over the delay, 4 · (0.01 + (0.02 + 0.08 · 2) · 0.25) = 0.22 m, so
    0.18 m is counted. A robot ahead of the belief, a belief not yet formed (NaN) or an
    expectation of rest (below 0.1 m/s) count nothing; what was counted fades by
    dt/surprise_memory a tick and is replaced only by a larger shortfall."""
    f, c = _surprise_state()
    K._surprise(f, c, 1.0, 0.0, 0.6, 0.0, 2.0, 0.0, 0.25, 0.01)
    assert f[K.LOST] == pytest.approx(0.4 - 0.22, abs=1e-12)
    f, c = _surprise_state(lost=0.18, memory=2.0)
    cases = [
        (1.0, 0.0, 1.5, 0.0, 2.0, 0.0),  # ahead of the belief
        (math.nan, math.nan, 0.6, 0.0, 2.0, 0.0),  # no belief (a lapse)
        (1.0, 0.0, 0.0, 0.0, 0.05, 0.0),  # expecting to be at rest
        (1.0, 0.0, 0.8, 0.0, 2.0, 0.0),  # short, but within the criterion
    ]
    for args in cases:
        before = f[K.LOST]
        K._surprise(f, c, *args, 0.25, 0.01)
        assert f[K.LOST] == pytest.approx(before * (1.0 - K.DT / 2.0), rel=1e-12)
    f, c = _surprise_state(lost=0.1)
    K._surprise(f, c, 1.0, 0.0, 0.3, 0.0, 0.0, 2.0, 0.25, 0.01)  # along y: nothing short
    assert f[K.LOST] == pytest.approx(0.1 * (1.0 - K.DT), rel=1e-12)
    K._surprise(f, c, 0.0, 1.0, 0.0, 0.3, 0.0, 2.0, 0.25, 0.01)  # 0.7 m short along y
    assert f[K.LOST] == pytest.approx(0.7 - 0.22, abs=1e-12)


@settings(max_examples=200, deadline=None)
@given(
    belief=st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
    seen=st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
    expected=st.tuples(st.floats(-6, 6), st.floats(-6, 6)),
    lost=st.floats(0, 3),
    threshold=st.floats(0, 20),
    memory=st.floats(0.05, 60),
)
def test_the_compiled_surprise_equals_its_python_source(belief, seen, expected, lost,
                                                         threshold, memory):  # fmt: skip
    """The kernel's ``_surprise`` and the Python function it is compiled from agree, and
    LOST never goes below 0 nor below its faded self."""
    outs = []
    for fn in (K._surprise, K._surprise.py_func):
        f, c = _surprise_state(lost=lost, memory=memory, threshold=threshold)
        fn(f, c, *belief, *seen, *expected, 0.3, 0.01)
        outs.append(f[K.LOST])
    assert outs[0] == pytest.approx(outs[1], rel=1e-12, abs=1e-15)
    assert outs[0] >= lost * (1.0 - K.DT / memory) - 1e-15 >= -1e-15


class _Proxy:
    """What a subject can see of an observation, and nothing else."""

    __slots__ = ("_o",)

    def __init__(self, obs):
        object.__setattr__(self, "_o", obs)

    def __getattr__(self, name):
        if name not in ("t", "position", "velocity", "target", "world"):
            raise AttributeError(f"the pilot read obs.{name}")
        return getattr(object.__getattribute__(self, "_o"), name)


@pytest.mark.parametrize("method", ["H", "R2"])
def test_the_surprise_push_is_blind_to_the_method(method):
    """Under R2 (the law's brake at the hallway's mouth) and H the pilot with the
    surprise push counts shortfalls; replaying the observations it saw to a fresh
    pilot with the same generator, outside any trial (so with no method anywhere),
    gives the same sticks: the same seen motion gives the same push."""
    params = replace(PilotParams(), surprise_gain=3.0, surprise_memory=1.5)
    seen, done, lost = [], [], []

    class Recording(SyntheticPilot):
        def reset(self, world, rng):
            self.rng_state = rng.bit_generator.state
            super().reset(world, rng)

        def act(self, obs):
            seen.append(Observation(obs.t, obs.position, obs.velocity, obs.target, obs.world))
            done.append(super().act(_Proxy(obs)))
            lost.append(self.state.f[K.LOST])
            return done[-1]

    pilot = Recording(params)
    run_trial("hallway-1", method, pilot, seed=4, max_time=60, engine="python")
    assert max(lost) > 0.01  # the mechanism was at work
    rng = np.random.default_rng()
    rng.bit_generator.state = pilot.rng_state
    fresh = SyntheticPilot(params)
    fresh.reset(seen[0].world, rng)
    assert [fresh.act(_Proxy(o)) for o in seen] == done


@pytest.mark.parametrize("method", ["C", "H", "R1", "R2", "R3"])
def test_the_compiled_loop_flies_the_surprise_push_as_the_python_stepper(method):
    """The engine's compiled loop and the Python ``Flight`` stepper (docs/pilot.md,
    "Speed") give the same log, to the bit, with the surprise push on, for drawn
    subjects of a population that has it."""
    subjects = draw_population(2, np.random.default_rng(3))
    for k, subject in enumerate(subjects):
        params = replace(subject, surprise_gain=4.0 + k, surprise_memory=1.5,
                         surprise_threshold=3.0)  # fmt: skip
        logs = [run_trial(f"hallway-{2 + k}", method, SyntheticPilot(params), seed=8,
                          max_time=60, engine=engine)
                for engine in ("python", "compiled")]  # fmt: skip
        pd.testing.assert_frame_equal(logs[0].log, logs[1].log, check_exact=True)
        assert logs[0].metrics == logs[1].metrics


def test_the_surprise_push_makes_r2_overshoot_past_the_exit():
    """Under R2 the robot reaches the hallway's exit fast and the law brakes it at the
    mouth (docs/method.md §5.6); the pilot believed it further on. With the surprise
    push it pushes harder as the scale recovers, and the robot runs past the last
    target; without it, hardly ever. (Median subject of the shipped ``paper``
    population, 8 trials.)"""
    from vsrc.pilots.population import load_population

    center = load_population("paper").center
    over = {}
    for gain in (0.0, 6.0):
        params = replace(center, surprise_gain=gain, surprise_memory=2.0)
        pilot = SyntheticPilot(params)
        trials = [run_trial(f"hallway-{1 + s % 4}", "R2", pilot, seed=s, max_time=90)
                  for s in range(8)]  # fmt: skip
        over[gain] = [t.metrics.d_overshoot for t in trials]
    assert sum(o > 0 for o in over[0.0]) <= 1
    assert sum(o > 0 for o in over[6.0]) >= 5  # 6 of 8 on the build machine
    assert np.mean(over[6.0]) > np.mean(over[0.0]) + 0.02
