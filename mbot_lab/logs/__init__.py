"""LCM event logs: reading, writing, decoding by channel, and summaries."""
