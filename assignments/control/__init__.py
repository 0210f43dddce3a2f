"""Student stubs for mbot_lab.control."""
