"""graspsmith.rigid.energy."""
