"""graspsmith.rigid.evaluate."""
