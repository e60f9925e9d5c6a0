"""``vsrc fly`` and ``vsrc study run``: click commands over :mod:`vsrc.app`.

Both are plain :class:`click.Command` objects (:data:`fly` and :data:`run`) for the
main command line to register. Importing this module imports neither pygame nor
the rest of the app; they load when a command runs.
"""

from __future__ import annotations

import math
from pathlib import Path

import click

from vsrc.cli.options import (
    FiniteFloatRange,
    filter_options,
    filter_options_from,
    max_time_type,
    param_options,
    params_from,
    vehicle_option,
)
from vsrc.core.controller import ALL_METHODS

__all__ = ["fly", "run"]


def _pair(text: str, kind, what: str) -> tuple:
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) != 2:
        raise click.BadParameter(f"{text!r} is not {what} (two values separated by a comma)")
    try:
        return kind(parts[0]), kind(parts[1])
    except ValueError:
        raise click.BadParameter(f"{text!r} is not {what}") from None


def _size(ctx, param, value: str) -> tuple[int, int]:
    parts = str(value).lower().split("x")
    try:
        w, h = (int(p) for p in parts)
    except ValueError:
        raise click.BadParameter(f"{value!r} is not WIDTHxHEIGHT, e.g. 1280x720") from None
    if w < 640 or h < 480:
        raise click.BadParameter(f"the window must be at least 640x480 px, got {value}")
    return w, h


def _axes(ctx, param, value: str | None) -> tuple[int, ...] | None:
    if value is None:
        return None
    parts = [p.strip() for p in str(value).split(",")]
    try:
        axes = tuple(int(p) for p in parts)
    except ValueError:
        raise click.BadParameter(f"{value!r} is not X,Y (2D) or RIGHT_X,RIGHT_Y,YAW,CLIMB (3D) "
                                 "axis numbers") from None  # fmt: skip
    if len(axes) not in (2, 4):
        raise click.BadParameter(f"{value!r}: give two axes X,Y (2D) or four "
                                 "RIGHT_X,RIGHT_Y,YAW,CLIMB (3D)")  # fmt: skip
    if min(axes) < 0:
        raise click.BadParameter(f"axis numbers must be >= 0, got {value}")
    return axes


VIEW_CHOICES = ("fpv", "top", "split")


def view_options(f):
    """Add ``--view``, ``--fov`` and ``--render-scale`` (the 3D views, docs/app.md)."""
    options = [
        click.option("--view", type=click.Choice(VIEW_CHOICES), default=None,
                     help="How a 3D world is shown: the robot's camera (fpv), the overhead "
                     "plan (top) or both (split). A 2D world has the overhead view only. "
                     "[default: fpv for a 3D world, top for a 2D one]"),
        click.option("--fov", type=FiniteFloatRange(30, 150), default=90.0, show_default=True,
                     help="The camera's horizontal field of view [degrees] (fpv, split)."),
        click.option("--render-scale", type=FiniteFloatRange(0.1, 1), default=0.5,
                     show_default=True,
                     help="Render the camera view at this fraction of its size and scale it "
                     "up (software OpenGL's cost grows with the pixels; 1: full size)."),
    ]  # fmt: skip
    for option in reversed(options):
        f = option(f)
    return f


def _csv_list(value: str | None, what: str) -> tuple[str, ...] | None:
    if value is None:
        return None
    items = tuple(s.strip() for s in value.split(",") if s.strip())
    if not items:
        raise click.BadParameter(f"must name at least one {what}, comma-separated")
    return items


def input_options(f):
    """Add ``--input`` and the joystick and window options to a command."""
    options = [
        click.option("--input", "input_spec", default="joystick", show_default=True,
                     metavar="joystick|keyboard|replay:FILE.csv",
                     help="Who moves the stick: an SDL joystick (hot-plug), the keyboard "
                     "(arrows/WASD, space = button; in 3D also R/F climb, Q/E yaw), or a "
                     "replay (columns stick_x, stick_y, button — in 3D stick_forward, "
                     "stick_right, stick_climb, stick_yaw, button; one row per 10 ms tick; a "
                     "trial's log.parquet works too)."),
        click.option("--axes", default=None, callback=_axes, metavar="X,Y|RX,RY,YAW,CLIMB",
                     help="Joystick axes: stick x and y (2D), or in 3D (mode 2) the right "
                     "stick's x and y, the left stick's x (yaw) and y (climb). [default: 0,1; "
                     "in 3D 3,4,0,1]"),
        click.option("--invert-x/--no-invert-x", default=False, show_default=True,
                     help="Negate the joystick's x axis."),
        click.option("--invert-y/--no-invert-y", default=True, show_default=True,
                     help="Negate the joystick's y axis (SDL reads forward as negative)."),
        click.option("--dead-zone", type=FiniteFloatRange(0, 1, max_open=True), default=0.05,
                     show_default=True, help="Joystick dead zone per axis [stick units]."),
        click.option("--button", type=click.IntRange(min=0), default=0, show_default=True,
                     help="Joystick button meaning 'reached' (0: the trigger)."),
        click.option("--size", default="1280x720", show_default=True, callback=_size,
                     metavar="WxH", help="Window size [px]."),
        click.option("--fps", type=FiniteFloatRange(10, 1000), default=None,
                     help="Frame rate cap [frames/s]. [default: the display's refresh rate]"),
    ]  # fmt: skip
    for option in reversed(options):
        f = option(f)
    return f


def _make_input(spec: str, axes, invert_x, invert_y, dead_zone, button, dims: int = 2):
    from vsrc.app.inputs import make_input

    if axes is not None and len(axes) != (4 if dims == 3 else 2):
        raise click.BadParameter(
            "a 3D world needs four axes RIGHT_X,RIGHT_Y,YAW,CLIMB (e.g. 3,4,0,1)" if dims == 3
            else "a 2D world needs two axes X,Y (e.g. 0,1)", param_hint="'--axes'")  # fmt: skip
    try:
        return make_input(
            spec, axes=axes, invert=(invert_x, invert_y), dead_zone=dead_zone, button=button,
            dims=dims,
        )  # fmt: skip
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="'--input'") from None


def _load_any(world_arg: str, robot_radius: float, hint: str = "'--world'"):
    """A 2D or 3D world, checked for ``robot_radius``; a bad one is one click error line."""
    from vsrc.sim.world import WorldError, check_world
    from vsrc.sim.world3d import World3D, check_world3d, load_any_world

    try:
        world = load_any_world(world_arg)
        if isinstance(world, World3D):
            check_world3d(world, robot_radius)
        else:
            check_world(world, robot_radius)
    except WorldError as exc:
        raise click.BadParameter(str(exc), param_hint=hint) from None
    return world


def _not_in_3d(what: str) -> None:
    raise click.UsageError(f"{what} is for 2D worlds only; a 3D flight flies the point mass "
                           "on the perfect 3D map (docs/app.md, 'Flying in 3D')")  # fmt: skip


def _view_of(world, view: str | None, hint: str = "'--view'") -> str:
    """The view a world is flown in: a 3D world's (fpv by default), or ``top`` for a 2D one
    (which has no other)."""
    from vsrc.sim.world3d import World3D, world3d_names

    if isinstance(world, World3D):
        return view or "fpv"
    if view in (None, "top"):
        return "top"
    lifted = f"{world.name}-3d"
    also = f" (its 3D form is {lifted})" if lifted in world3d_names() else ""
    raise click.BadParameter(
        f"{view} needs a 3D world; {world.name} is a 2D world{also}: fly a 3D world or use "
        "--view top", param_hint=hint)  # fmt: skip


def _check_headless(headless: bool, frames: int | None, why: str) -> None:
    if headless and frames is None:
        raise click.UsageError(f"--headless needs --frames N ({why})")


def _open_lsl(source_id: str, info: dict):
    """The LSL outlets, announced on the console (ImportError without pylsl)."""
    from vsrc.app.lsl import LslStreams

    streams = LslStreams("vsrc", source_id=source_id, info=info)
    click.echo(f"LSL: streams vsrc-markers (Markers) and vsrc-state (vsrc-state, 100 Hz), "
               f"source ids {source_id}-markers, {source_id}-state")  # fmt: skip
    return streams


def _fmt(value: float, unit: str) -> str:
    return f"{value:.3f} {unit}" if math.isfinite(value) else "n/a"


# --- vsrc fly --------------------------------------------------------------------------------


@click.command("fly", context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("world_pos", metavar="[WORLD]", required=False, default=None)
@click.option("--world", "world_arg", default=None, metavar="NAME|PATH",
              help="A built-in world (2D or 3D) or a world TOML file; also the first "
              "argument. [default: hallway-1]")  # fmt: skip
@click.option("--method", default="R3", show_default=True,
              type=click.Choice(ALL_METHODS),
              help="The rate-control law.")  # fmt: skip
@input_options
@click.option("--hud/--no-hud", default=False, show_default=True,
              help="Start with the HUD on (H toggles it).")  # fmt: skip
@click.option("--overlay/--no-overlay", default=False, show_default=True,
              help="Start with the critical-region overlay on (O toggles it).")  # fmt: skip
@click.option(
    "--headless",
    is_flag=True,
    help="No window (SDL dummy driver); 1/60 s of flight per frame. Needs --frames.",
)
@click.option("--frames", type=click.IntRange(min=1), default=None,
              help="Stop after N frames (flight and metrics card together).")  # fmt: skip
@click.option("--screenshot", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Save the last frame as a PNG.")  # fmt: skip
@click.option("--log", "log_dir", type=click.Path(file_okay=False, path_type=Path),
              default=None, help="Save the flight into DIR: log.parquet, metrics.json "
              "(and trajectory.png with matplotlib), as `vsrc simulate` does.")  # fmt: skip
@click.option("--max-time", type=max_time_type(), default=300.0,
              show_default=True, help="Time limit from the first command [s].")  # fmt: skip
@click.option("--sensor", "sensor_spec", default=None, metavar="SPEC",
              help="'map' (every wall, the default) or "
              "'lidar[:beams=360,range=8,noise=0.01,dropout=0.02,rate=20]'.")  # fmt: skip
@vehicle_option
@filter_options
@param_options
@click.option("--lsl", "lsl_on", is_flag=True,
              help="Send markers and the 100 Hz state to Lab Streaming Layer (streams "
              "vsrc-markers, vsrc-state; needs vsrc[lsl]).")  # fmt: skip
@view_options
def fly(world_pos, world_arg, method, input_spec, axes, invert_x, invert_y, dead_zone, button,
        size, fps, hud, overlay, headless, frames, screenshot, log_dir, max_time, sensor_spec,
        vehicle, lsl_on, view, fov, render_scale, **param_values):  # fmt: skip
    """Fly one trial in a window: an overhead view, physics at 100 Hz.

    A 3D world is flown in 3D: from the robot's camera (--view fpv, the default), from
    above (top) or both (split). Fly the green robot to the red targets in order;
    press the button (trigger, space) inside each. Keys: H HUD, O critical-region
    overlay, Q or Esc quit; in 3D W A S D move, R/F climb and descend, Q/E yaw, and
    only Esc quits. At the end the metrics are shown and printed.
    """
    params = params_from(param_values)
    options = filter_options_from(param_values)
    _check_headless(headless, frames, "nobody can press Q in a headless run")
    if screenshot is not None and screenshot.suffix.lower() != ".png":
        raise click.BadParameter("the screenshot must be a .png file", param_hint="'--screenshot'")
    if world_pos is not None and world_arg is not None:
        raise click.UsageError("give the world once: as the argument or as --world")
    world = _load_any(world_pos or world_arg or "hallway-1", params.robot_radius)
    view = _view_of(world, view)
    from vsrc.sim.world3d import World3D

    if isinstance(world, World3D):
        from vsrc.sim.plants import DEFAULT_VEHICLE, make_vehicle, vehicle_spec

        if sensor_spec not in (None, "map"):
            _not_in_3d("--sensor")
        vehicle3 = None
        if vehicle != vehicle_spec(make_vehicle(DEFAULT_VEHICLE)):
            from vsrc.sim.vehicles3d import make_vehicle3

            try:  # the vehicle's 3D form (lag, px4-like, rotorpy:SET, with its parameters)
                vehicle3 = make_vehicle3(vehicle)
            except (ValueError, ImportError) as exc:
                raise click.BadParameter(f"a 3D flight: {exc}", param_hint="'--vehicle'") from None
        if lsl_on:
            _not_in_3d("--lsl")
        _fly3d(world, method, input_spec, axes, invert_x, invert_y, dead_zone, button, size, fps,
               hud, overlay, headless, frames, screenshot, log_dir, max_time, view, fov,
               render_scale, params, options, vehicle3)  # fmt: skip
        return
    from vsrc.sim.lidar import parse_sensor_spec

    try:
        sensor = parse_sensor_spec(sensor_spec)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="'--sensor'") from None
    try:
        from vsrc.app.fly import fly as fly_world

        inputs = _make_input(input_spec, axes, invert_x, invert_y, dead_zone, button)
        lsl = _open_lsl("vsrc", {"world": world.name}) if lsl_on else None
        result = fly_world(
            world,
            method,
            inputs,
            hud=hud,
            overlay=overlay,
            headless=headless,
            frames=frames,
            screenshot=screenshot,
            log_dir=log_dir,
            size=size,
            max_time=max_time,
            fps=fps,
            sensor=sensor,
            params=params,
            vehicle=vehicle,
            controller_options=options,
            lsl=lsl,
        )
    except ImportError as exc:
        raise click.ClickException(str(exc)) from None
    except OSError as exc:
        raise click.ClickException(f"cannot write: {exc}") from None
    trial = result.trial
    click.echo(f"{world.name}, method {method}: {result.outcome}")
    if trial is None:
        click.echo("  the stick never moved: nothing to report")
    else:
        m = trial.metrics
        for name, value, unit in (("t_trial", m.t_trial, "s"), ("d_total", m.d_total, "m"),
                                  ("t_collision", m.t_collision, "s"),
                                  ("d_overshoot", m.d_overshoot, "m")):  # fmt: skip
            click.echo(f"  {name:<12} {_fmt(value, unit)}")
        click.echo(f"  {'completed':<12} {'yes' if trial.completed else 'no'}")
    rate = result.frame_rate
    if math.isfinite(rate):
        click.echo(f"  {result.frames} frames drawn at {rate:.0f} frames/s")
    for path in result.paths.values():
        click.echo(f"wrote {path}")


def _fly3d(world, method, input_spec, axes, invert_x, invert_y, dead_zone, button, size, fps,
           hud, overlay, headless, frames, screenshot, log_dir, max_time, view, fov, render_scale,
           params, options, vehicle=None) -> None:  # fmt: skip
    """``vsrc fly`` on a 3D world (:func:`vsrc.app.fly3d.fly3d`)."""
    from vsrc.core.controller import RateController

    try:
        RateController(method, params, dims=3, **(options or {}))
    except ValueError as exc:  # a baseline without a 3D form
        raise click.BadParameter(str(exc), param_hint="'--method'") from None
    try:
        from vsrc.app.fly3d import fly3d
        from vsrc.app.fpv import FpvError

        inputs = _make_input(input_spec, axes, invert_x, invert_y, dead_zone, button, dims=3)
        try:
            result = fly3d(world, method, inputs, view=view, params=params, hud=hud,
                           overlay=overlay, headless=headless, frames=frames,
                           screenshot=screenshot, log_dir=log_dir, size=size, max_time=max_time,
                           fps=fps, fov=fov, render_scale=render_scale,
                           controller_options=options, vehicle=vehicle)  # fmt: skip
        except FpvError as exc:
            raise click.ClickException(f"{exc}; --view top needs no OpenGL") from None
    except ImportError as exc:
        raise click.ClickException(str(exc)) from None
    except OSError as exc:
        raise click.ClickException(f"cannot write: {exc}") from None
    trial = result.trial
    click.echo(f"{world.name}, method {method}, view {view}: {result.outcome}")
    if trial is None:
        click.echo("  the stick never moved: nothing to report")
    else:
        m = trial.metrics
        for name, value, unit in (("t_trial", m.t_trial, "s"), ("d_total", m.d_total, "m"),
                                  ("t_contact", m.t_contact, "s"),
                                  ("d_overshoot", m.d_overshoot, "m"),
                                  ("clearance", m.least_clearance, "m")):  # fmt: skip
            click.echo(f"  {name:<12} {_fmt(value, unit)}")
        click.echo(f"  {'completed':<12} {'yes' if trial.completed else 'no'}")
    rate = result.frame_rate
    if math.isfinite(rate):
        click.echo(f"  {result.frames} frames drawn at {rate:.0f} frames/s")
    for path in result.paths.values():
        click.echo(f"wrote {path}")


# --- vsrc study run --------------------------------------------------------------------------


@click.command("run", context_settings={"help_option_names": ["-h", "--help"]})
@click.option("--subject", type=click.IntRange(min=1), required=True,
              help="Subject number (from 1): picks the method order.")  # fmt: skip
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), required=True,
              help="Study directory (created; every subject of a study shares it).")  # fmt: skip
@click.option("--methods", default=None,
              help="Comma-separated methods. [default: C,H,R1,R2,R3]")  # fmt: skip
@click.option("--worlds", default=None,
              help="Comma-separated worlds. [default: hallway-1..4]")  # fmt: skip
@click.option("--seed", type=int, default=0, show_default=True,
              help="Seed of the world orders.")  # fmt: skip
@click.option("--repetitions", type=click.IntRange(min=1), default=2, show_default=True,
              help="Flights of each world per method block.")  # fmt: skip
@input_options
@click.option("--practice-seconds", type=FiniteFloatRange(0, 3600), default=60.0,
              show_default=True, help="Length of the practice flight [s]; 0: none.")  # fmt: skip
@click.option("--practice-world", default="hallway-1", show_default=True, metavar="NAME|PATH",
              help="World of the practice flight (flown under method C); a 3D study's "
              "default is hallway-1-3d.")  # fmt: skip
@click.option(
    "--max-time",
    type=max_time_type(),
    default=300.0,
    show_default=True,
    help="Time limit of a trial from its first command [s].",
)
@click.option(
    "--headless",
    is_flag=True,
    help="No window; 1/60 s per frame (for automated runs). Needs --frames.",
)
@click.option(
    "--frames",
    type=click.IntRange(min=1),
    default=None,
    help="Stop after N frames, as if quit (the session can be resumed).",
)
@click.option("--consent", "consent_file", type=click.Path(dir_okay=False, path_type=Path),
              default=None, metavar="FILE",
              help="The consent text (UTF-8 text or markdown) the subject reads and accepts "
              "first; a refusal ends the session with nothing recorded.")  # fmt: skip
@click.option("--no-consent", is_flag=True,
              help="Show no consent text: consent was taken outside the app (e.g. on "
              "paper); the subject's record says so. One of --consent/--no-consent is "
              "required.")  # fmt: skip
@click.option("--demographics", "demographics_file", default=None, metavar="FILE",
              type=click.Path(dir_okay=False, path_type=Path),
              help="The demographics form (TOML, docs/app.md) [default: the shipped one: "
              "age, gender, handedness, games, drones, joysticks].")  # fmt: skip
@click.option("--no-demographics", is_flag=True, help="Ask no demographics.")
@click.option("--lsl", "lsl_on", is_flag=True,
              help="Send markers and every flight's 100 Hz state to Lab Streaming Layer "
              "(streams vsrc-markers, vsrc-state; needs vsrc[lsl]).")  # fmt: skip
@view_options
@param_options
def run(subject, out, methods, worlds, seed, repetitions, input_spec, axes, invert_x, invert_y,
        dead_zone, button, size, fps, practice_seconds, practice_world, max_time, headless,
        frames, consent_file, no_consent, demographics_file, no_demographics, lsl_on, view,
        fov, render_scale, **param_values):  # fmt: skip
    """Run one subject's study session (docs/method.md §10), or resume it.

    Consent (--consent FILE), demographics, practice, then every method block in the
    subject's Williams order (methods shown only as "Method 1" ... "Method 5"),
    NASA-TLX and a comment after each block, three rankings and a last comment at the
    end. Every trial and form is saved into OUT the moment it ends; run the same
    command again after a crash or a quit to go on at the next unfinished step.
    Q or Esc pauses (Esc only while typing or in a 3D flight); pressed again, quits.
    With 3D --worlds (e.g. hallway-1-3d,window) the flights are 3D, shown in --view
    (fpv by default).
    """
    from vsrc.app.fpv import FpvError
    from vsrc.app.intake import IntakeError
    from vsrc.sim.world import WorldError, world_names
    from vsrc.study.storage import StudyDirError

    params = params_from(param_values)
    _check_headless(headless, frames, "nobody can press the button in a headless session")
    if (consent_file is None) == (not no_consent):
        raise click.UsageError(
            "give --consent FILE (the text the subject reads and accepts first) or "
            "--no-consent (consent taken outside the app, e.g. on paper)"
            if consent_file is None else "give --consent FILE or --no-consent, not both"
        )  # fmt: skip
    if demographics_file is not None and no_demographics:
        raise click.UsageError("give --demographics FILE or --no-demographics, not both")
    try:
        from vsrc.app.intake import load_consent, load_demographics

        consent = None if consent_file is None else load_consent(consent_file)
    except IntakeError as exc:
        raise click.BadParameter(str(exc), param_hint="'--consent'") from None
    try:
        demographics = None if no_demographics else load_demographics(demographics_file)
    except IntakeError as exc:
        raise click.BadParameter(str(exc), param_hint="'--demographics'") from None
    try:
        from vsrc.app.session import SessionConfig, run_session

        config = SessionConfig(
            subject=subject,
            methods=_csv_list(methods, "method") or ("C", "H", "R1", "R2", "R3"),
            worlds=_csv_list(worlds, "world") or world_names(),
            seed=seed,
            repetitions=repetitions,
            practice_seconds=practice_seconds,
            practice_world=practice_world,
            max_time=max_time,
            params=params,
            consent=consent,
            demographics=demographics,
            view=view,
            fov=fov,
            render_scale=render_scale,
        )
        if lsl_on and config.dims == 3:
            raise click.UsageError("--lsl: LSL streams carry 2D flights only; a 3D study runs "
                                   "without --lsl")  # fmt: skip
        inputs = _make_input(input_spec, axes, invert_x, invert_y, dead_zone, button,
                             dims=config.dims)  # fmt: skip
        if no_consent:
            click.echo(f"Subject {subject}: no consent screen (--no-consent); the subject's "
                       "record notes consent as taken outside the app.")  # fmt: skip
        lsl = (_open_lsl(f"vsrc-s{subject:03d}", {"subject": subject, "study": str(out)})
               if lsl_on else None)  # fmt: skip
        result = run_session(
            out,
            config,
            inputs,
            input_name=input_spec,
            headless=headless,
            size=size,
            fps=fps,
            max_frames=frames,
            lsl=lsl,
        )
    except ImportError as exc:
        raise click.ClickException(str(exc)) from None
    except (ValueError, WorldError, StudyDirError) as exc:
        raise click.ClickException(str(exc)) from None
    except OSError as exc:
        raise click.ClickException(f"cannot write into {out}: {exc}") from None
    except FpvError as exc:  # no OpenGL context for the camera view
        raise click.ClickException(f"{exc}; --view top needs no OpenGL") from None
    saved = f"{len(result.done)} step(s) saved now"
    if result.status == "refused":
        click.echo(f"Subject {subject} did not consent: the session ended and nothing was "
                   f"recorded in {out}.")  # fmt: skip
    elif result.status == "finished":
        click.echo(f"Subject {subject}: session complete ({saved}) in {out}")
    else:
        click.echo(
            f"Subject {subject}: stopped before the {result.remaining[0]} ({saved}); "
            "run the same command to go on."
        )
