"""Grading BotLab submissions stage by stage against the report metrics."""
