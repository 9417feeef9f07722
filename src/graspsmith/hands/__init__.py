"""graspsmith.hands."""
