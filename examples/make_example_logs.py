"""Make the example logs of examples/data/ from a coopsteer run: a small MCAP file and a ROS 2 bag.

    .venv/bin/python examples/make_example_logs.py [OUT_DIR]

Simulates Scenario A, participant 1, gain-tuned, seed 2015, keeps its first 60 s (the first
lane change and the return) at 25 Hz so that each file stays under 1 MB, and writes

* ``drive.mcap``: JSON channels ``/coopsteer/steering_wheel`` (ASAM OSI VehicleSteeringWheel
  layout) and ``/coopsteer/status``; open it in Foxglove or PlotJuggler;
* ``drive_rosbag2/``: the same topics as a ROS 2 bag (SQLite storage, message definitions inside).

Both import back without a mapping (``coopsteer import examples/data/drive.mcap``).
"""

from __future__ import annotations

import sys
from pathlib import Path

SECONDS = 60.0
EVERY = 4  # of the 100 Hz log rows: 25 Hz


def make(out_dir: Path) -> tuple[Path, Path]:
    """Write ``drive.mcap`` and ``drive_rosbag2/`` into ``out_dir``; returns their paths."""
    from coopsteer.config import Settings
    from coopsteer.driver.population import sample
    from coopsteer.logs import export_log
    from coopsteer.scenario import load_scenario
    from coopsteer.sim.run import Trial, run_trial

    settings = Settings().with_condition("gain_tuned")
    person = sample(1, 2015, settings.driver)[0]
    result = run_trial(Trial(settings, person, load_scenario("A"), 2015))
    frame = result.to_pandas()
    frame = frame[frame["t"] <= SECONDS].iloc[::EVERY].reset_index(drop=True)
    meta = {**result.meta, "example": f"first {SECONDS:.0f} s at {100 / EVERY:.0f} Hz"}
    out_dir.mkdir(parents=True, exist_ok=True)
    mcap = export_log(frame, meta, out_dir / "drive.mcap", "mcap")
    bag = export_log(frame, meta, out_dir / "drive_rosbag2", "rosbag2")
    return mcap, bag


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).with_name("data")
    for path in make(target):
        size = sum(p.stat().st_size for p in ([path] if path.is_file() else path.rglob("*")))
        print(f"{path}: {size / 1024:.0f} KiB")
