"""Exports of graspsmith results to other tools' formats (imported on demand, never by
``graspsmith.data``): ``dexgraspbench`` writes DexGraspBench's grasp and object files."""
