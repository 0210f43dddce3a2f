"""Path planning and frontier exploration (report II.C)."""
