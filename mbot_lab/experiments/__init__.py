"""The report's experiments, one function each, above the sources and the stack.

A command, a bench, a grader stage and the report are thin shells over these functions, so a figure
means the same thing wherever it is printed. Each takes a `mbot_lab.components.Registry` (the
student's components or the reference) and returns plain data: numbers, arrays, dicts.

- `calibration.calibration_sweep`: the duty sweep and the duty ↔ speed fit (II.A.1).
- `step_test.wheel_step_test`, `step_test.body_step_test`: the controllers' step responses (II.A.1).
- `drive_square.drive_square`: the drive square's final error (II.A).
- `drive_route.drive_route`: a drive along a world's route, optionally recorded (`mbot-lab sim`).
- `exploration.run_exploration`: exploration on the simulator, explored fraction and return error.
- `plan_test.run_tests`: the BotLab A* test (Tables VI, VII).
- `replay.replay_log`: a course or simulator log replayed and scored (Table V).
- `filter_timing.UpdateTiming`: the particle filter's update time per particle count (Table IV).
"""
