"""Write the example ROS bag that ships with wmrdyn (``src/wmrdyn/data/bags/example``, read by
:func:`wmrdyn.io.log.example_bag`), from a seeded simulation: the same bytes on every run of the same
library versions, and the same log on any (``tests/test_log.py`` checks both).

An 8 s run of the differential drive of ``tests/bag_fixtures.py`` (10 kg chassis, I_cz 0.3 kg m^2, centroid
(0.06, 0.02) m, wheels of radius 0.08 m on a half track of 0.2 m, 0.6 kg, spin inertia 0.004 kg m^2, yaw
inertia 0.002 kg m^2) under multisine wheel torques (seed 1), recorded as its drivers would:

- ``/odom`` (nav_msgs/Odometry) at 100 Hz in the child frame ``base_footprint``, 0.08 m ahead of B and
  0.02 m to its left (so ``frames={"base_footprint": (-0.08, -0.02, 0.0)}``), its twist with white noise
  of 1e-3 m/s and rad/s;
- ``/joint_states`` (sensor_msgs/JointState) at 200 Hz, stamped 4 ms after the odometry, the joints
  ``wheel_left_joint`` and ``wheel_right_joint``: angles and rates with noise, efforts exact;
- ``/imu`` (sensor_msgs/Imu) at 200 Hz, its yaw rate with noise;

1 % of the messages dropped (seed 0), rosbag2 with MCAP storage compressed whole (zstd), under 300 kB.

    python tools/make_example_bag.py            # rewrites src/wmrdyn/data/bags/example
    python tools/make_example_bag.py --out DIR  # writes DIR/example instead
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET = ROOT / "src" / "wmrdyn" / "data" / "bags" / "example"
DURATION = 8.0  # [s]
FOOTPRINT = (0.08, 0.02, 0.0)  # the odometry child frame's pose in B: x [m], y [m], yaw [rad]
FRAMES = {"base_footprint": (-0.08, -0.02, 0.0)}  # the pose of B in it: Log.from_bag's frames=


def fixtures():
    """tests/bag_fixtures.py: the simulation and the writer the tests use."""
    sys.path.insert(0, str(ROOT / "tests"))
    import bag_fixtures

    return bag_fixtures


def recording():
    """The messages of the example run (seeded: the same on every run)."""
    bf = fixtures()
    rec = bf.record(bf.simulate(DURATION, seed=1), seed=0, footprint=FOOTPRINT)
    rec.cmd = {}  # an open-loop run under efforts: no commands to record
    return rec


def write(folder: Path) -> Path:
    """Write the bag to ``folder`` (a rosbag2 folder named ``example``, replaced whole); returns it."""
    folder = Path(folder)
    with tempfile.TemporaryDirectory(dir=folder.parent) as tmp:
        path = fixtures().write(Path(tmp) / folder.name, recording(), kind="mcap", compress=True)
        if folder.exists():
            shutil.rmtree(folder)
        shutil.move(str(path), str(folder))
    return folder


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, help="write DIR/example instead of the package's bag")
    args = parser.parse_args(argv)
    folder = TARGET if args.out is None else args.out / "example"
    folder.parent.mkdir(parents=True, exist_ok=True)
    write(folder)
    size = sum(f.stat().st_size for f in folder.iterdir())
    print(f"wrote {folder} ({size / 1000:.0f} kB: {', '.join(sorted(f.name for f in folder.iterdir()))})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
