"""The pymunk world simulator of the MBot.

- `mbot_lab.sim.worlds`: `load_world(name_or_path)`, `list_worlds()`, `World` (walls, start, route,
  ground-truth `occupancy_grid()`, `reachable()` area).
- `mbot_lab.sources.sim.SimSource`: the simulator as a Source (physics, motors, sensors, Pico).
- `mbot_lab.sim.routes`: waypoints for the RTR motion controller in the odometry frame, and the
  distance a drive really covered; `mbot_lab.sim.recorder.Recorder` writes a bus to an LCM log.
- `mbot_lab.sim.noise.SimNoise`: the default (a real robot's) noise, or none.
- `mbot_lab.sim.reveal_world`: an ideal-lidar stand-in for the simulator and SLAM, for testing
  exploration.

The experiments that run on the simulator (drive square, routes, step tests, calibration,
exploration) are in `mbot_lab.experiments`; nothing here imports them, the sources or the commands.
"""

from mbot_lab.sim.noise import SimNoise
from mbot_lab.sim.worlds import World, list_worlds, load_world

__all__ = ["SimNoise", "World", "list_worlds", "load_world"]
