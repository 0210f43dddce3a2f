"""Wheel odometry and gyrodometry (report II.A.2-3)."""
