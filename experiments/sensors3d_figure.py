"""The figure of docs/worlds3d.md's sensors: what the depth camera and the LIDAR see.

Run with ``python experiments/sensors3d_figure.py --out docs/img/sensors3d-warehouse.png``.
The robot stands in the warehouse's aisle (x 6, y 5, z 1.6 m) turned 20° to the left;
left, the depth camera's true depth image (D435-like at 424 × 240, ``downsample=2``, no
noise); right, one LIDAR revolution (VLP-16-like, 0.2°, with its noise and dropouts)
seen from above, coloured by height.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from vsrc.files import write_atomic
from vsrc.sim.sensors3d import DepthCamera, DepthCameraParams, Lidar3D
from vsrc.sim.world3d import load_world3d

POSITION = np.array([6.0, 5.0, 1.6])  # [m]
YAW = math.radians(20.0)


def figure():
    from matplotlib.figure import Figure

    world = load_world3d("warehouse")
    depth = DepthCamera(world, DepthCameraParams(downsample=2)).depth_image(POSITION, yaw=YAW)
    scan = Lidar3D(world).scan(POSITION, np.random.default_rng(0), yaw=YAW)
    fig = Figure(figsize=(10, 3.4), layout="constrained")
    cam, top = fig.subplots(1, 2, width_ratios=[1.0, 1.25])
    im = cam.imshow(depth, cmap="viridis_r", vmin=0, vmax=10, interpolation="nearest")
    cam.set_title("depth camera, 87° × 58° (white: beyond 10 m)", fontsize=9)
    cam.set_xticks([])
    cam.set_yticks([])
    fig.colorbar(im, ax=cam, label="depth [m]", shrink=0.85)
    q = scan.points
    dots = top.scatter(
        q[:, 0], q[:, 1], s=0.4, c=q[:, 2], cmap="plasma", vmin=0, vmax=6, rasterized=True
    )
    top.plot(*POSITION[:2], "o", color="tab:green", ms=6)
    top.set_aspect("equal")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_title(f"LIDAR, one revolution: {len(q):,} returns (from above)", fontsize=9)
    fig.colorbar(dots, ax=top, label="z [m]", shrink=0.85)
    return fig


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--dpi", type=int, default=110)
    args = parser.parse_args()
    import io

    buffer = io.BytesIO()
    figure().savefig(buffer, format="png", dpi=args.dpi)
    write_atomic(args.out, buffer.getvalue())
    print(args.out)


if __name__ == "__main__":
    main()
