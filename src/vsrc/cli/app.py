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


def _axes(ctx, param, value: str) -> tuple[int, int]:
    axes = _pair(value, int, "X,Y axis numbers")
    if min(axes) < 0:
        raise click.BadParameter(f"axis numbers must be >= 0, got {value}")
    return axes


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
                     "(arrows/WASD, space = button), or a replay (columns stick_x, stick_y, "
                     "button; one row per 10 ms tick; a trial's log.parquet works too)."),
        click.option("--axes", default="0,1", show_default=True, callback=_axes,
                     metavar="X,Y", help="Joystick axes for stick x and y."),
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


def _make_input(spec: str, axes, invert_x, invert_y, dead_zone, button):
    from vsrc.app.inputs import make_input

    try:
        return make_input(
            spec, axes=axes, invert=(invert_x, invert_y), dead_zone=dead_zone, button=button
        )
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="'--input'") from None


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
@click.option("--world", "world_arg", default="hallway-1", show_default=True,
              metavar="NAME|PATH", help="A built-in world or a world TOML file.")  # fmt: skip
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
def fly(world_arg, method, input_spec, axes, invert_x, invert_y, dead_zone, button, size, fps,
        hud, overlay, headless, frames, screenshot, log_dir, max_time, sensor_spec, vehicle,
        lsl_on, **param_values):  # fmt: skip
    """Fly one trial in a window: an overhead view, physics at 100 Hz.

    Fly the green robot to the red targets in order; press the button (trigger,
    space) inside each. Keys: H HUD, O critical-region overlay, Q or Esc quit. At the
    end the four metrics are shown and printed.
    """
    from vsrc.sim.world import WorldError, check_world, load_world

    params = params_from(param_values)
    options = filter_options_from(param_values)
    _check_headless(headless, frames, "nobody can press Q in a headless run")
    if screenshot is not None and screenshot.suffix.lower() != ".png":
        raise click.BadParameter("the screenshot must be a .png file", param_hint="'--screenshot'")
    try:
        world = load_world(world_arg)
        check_world(world, params.robot_radius)
    except WorldError as exc:
        raise click.BadParameter(str(exc), param_hint="'--world'") from None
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
              help="World of the practice flight (flown under method C).")  # fmt: skip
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
@param_options
def run(subject, out, methods, worlds, seed, repetitions, input_spec, axes, invert_x, invert_y,
        dead_zone, button, size, fps, practice_seconds, practice_world, max_time, headless,
        frames, consent_file, no_consent, demographics_file, no_demographics, lsl_on,
        **param_values):  # fmt: skip
    """Run one subject's study session (docs/method.md §10), or resume it.

    Consent (--consent FILE), demographics, practice, then every method block in the
    subject's Williams order (methods shown only as "Method 1" ... "Method 5"),
    NASA-TLX and a comment after each block, three rankings and a last comment at the
    end. Every trial and form is saved into OUT the moment it ends; run the same
    command again after a crash or a quit to go on at the next unfinished step.
    Q or Esc pauses (Esc only while typing); pressed again, quits.
    """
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
        )
        inputs = _make_input(input_spec, axes, invert_x, invert_y, dead_zone, button)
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
