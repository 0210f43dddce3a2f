"""The subcommands of `mbot-lab`, one module each (see mbot_lab.cli)."""
