"""SLAM: the occupancy grid, mapping, and Monte Carlo localization (report part II.B)."""
