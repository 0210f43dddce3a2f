"""Student stubs for mbot_lab.planning."""
