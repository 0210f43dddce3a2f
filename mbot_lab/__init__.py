"""mbot-lab: the ROB 550 BotLab pipeline for the MBot, as reference components behind student stubs."""

__version__ = "0.1.0"
