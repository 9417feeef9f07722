"""graspsmith.objects."""
