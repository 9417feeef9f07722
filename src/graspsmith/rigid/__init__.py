"""graspsmith.rigid."""
