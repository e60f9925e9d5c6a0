"""``vsrc tune``: a vehicle from its flight log, and the filter's options for it."""

from __future__ import annotations

from pathlib import Path

import click

__all__ = ["tune_cmd"]


@click.command("tune")
@click.argument("log", type=click.Path(path_type=Path))
@click.option("--out", "out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="The --config file to write (FILE.toml); FILE.md and FILE.png "
              "beside it.")  # fmt: skip
@click.option("--cmd-topic", default="/cmd_vel", show_default=True,
              help="A ROS 2 bag's command topic (geometry_msgs/Twist, body frame).")  # fmt: skip
@click.option("--odom-topic", default="/odom", show_default=True,
              help="A ROS 2 bag's odometry topic (nav_msgs/Odometry).")  # fmt: skip
def tune_cmd(log, out, cmd_topic, odom_topic) -> None:
    """Identify a vehicle from a flight log and write the --config file that makes the
    filter safe on it.

    LOG is a CSV or Parquet file with columns t, vx, vy, cmd_x, cmd_y (a vsrc trial log
    has them), a ROS 2 bag (/cmd_vel and /odom) or a PX4 ULog (.ulg). The vehicle is
    fitted as `lag` (delay, time constant, acceleration and jerk limits); the options
    are checked under the attack programs on the fitted vehicle (docs/vehicles.md).
    """
    from vsrc.tune import TuneError, tune

    try:
        fit, options, result = tune(log, out, cmd_topic=cmd_topic, odom_topic=odom_topic,
                                    echo=click.echo)  # fmt: skip
    except TuneError as exc:
        raise click.ClickException(str(exc)) from None
    except ImportError as exc:  # matplotlib for the figure
        raise click.ClickException(f"{exc}: pip install 'vsrc[tune]'") from None
    except OSError as exc:
        raise click.BadParameter(
            f"cannot write {out}: {exc.strerror or exc}", param_hint="'--out'"
        ) from None
    click.echo(
        f"wrote {out} (a_max {options.a_max:g}, latency {options.latency:g}, margin "
        f"{options.margin:g}, shaper {options.shaper.accel:g}, region_speed "  # type: ignore[union-attr]
        f"{options.region_speed}: 0 of {result['trials']} attack trials touched), "
        f"{out.with_suffix('.md')}, {out.with_suffix('.png')}"
    )
