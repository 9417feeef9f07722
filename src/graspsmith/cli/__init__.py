"""graspsmith.cli."""
