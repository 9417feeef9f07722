"""graspsmith.data."""
