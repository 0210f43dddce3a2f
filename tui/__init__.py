"""The Textual terminal UI of mbot-lab."""
