"""The pymunk world simulator of the MBot."""
