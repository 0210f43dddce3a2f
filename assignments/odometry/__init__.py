"""Student stubs for mbot_lab.odometry."""
