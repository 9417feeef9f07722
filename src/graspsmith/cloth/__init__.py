"""graspsmith.cloth."""
