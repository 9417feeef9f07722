"""graspsmith.geometry."""
