"""graspsmith.rigid.optimize."""
