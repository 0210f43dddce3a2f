"""Student stubs for mbot_lab.slam."""
