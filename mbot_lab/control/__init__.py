"""Controllers: PID, motor calibration, wheel-speed, body-frame and RTR motion control (report II.A.1)."""
