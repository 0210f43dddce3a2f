"""The pymunk world simulator of the MBot.

- `mbot_lab.sim.worlds`: `load_world(name_or_path)`, `list_worlds()`, `World` (walls, start, route,
  ground-truth `occupancy_grid()`, `reachable()` area).
- `mbot_lab.sources.sim.SimSource`: the simulator as a Source (physics, motors, sensors, Pico).
- `mbot_lab.sim.routes`: drive waypoints with the RTR motion controller (`drive_route`,
  `drive_square`); `mbot_lab.sim.recorder.Recorder` writes a bus to an LCM log.
- `mbot_lab.sim.noise.SimNoise`: the default (a real robot's) noise, or none.
"""

from mbot_lab.sim.noise import SimNoise
from mbot_lab.sim.worlds import World, list_worlds, load_world

__all__ = ["SimNoise", "World", "list_worlds", "load_world"]
