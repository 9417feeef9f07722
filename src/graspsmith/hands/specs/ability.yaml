# Psyonic Ability Hand (right), robosuite-models MJCF. The file models all 10 joints as
# independent (each with its own motor); the real hand's q2 = f(q1) finger linkage is not
# in the file, so it is not imposed here either. 10 DoF.
name: ability
description: Psyonic Ability Hand right (robosuite-models), 10 joints, 10 DoF
model: {package: robosuite_models, path: assets/grippers/ability_right_hand.xml}
root_body: base
contact_links:
  thumb_base: 4
  thumb_L1: 4
  thumb_L2: 12
  index_L1: 8
  index_L2: 8
  middle_L1: 8
  middle_L2: 8
  ring_L1: 8
  ring_L2: 8
  pinky_L1: 8
  pinky_L2: 8
grasp_types:
  power: all
  precision: [index_L2, middle_L2, thumb_L2]
  pinch: [index_L2, thumb_L2]
fingers:
  thumb: [thumb_q1, thumb_q2]
  index: [index_q1, index_q2]
  middle: [middle_q1, middle_q2]
  ring: [ring_q1, ring_q2]
  pinky: [pinky_q1, pinky_q2]
default_q:
  thumb_q1: -1.2
  thumb_q2: 0.3
  index_q1: 0.3
  index_q2: 0.3
  middle_q1: 0.3
  middle_q2: 0.3
  ring_q1: 0.3
  ring_q2: 0.3
  pinky_q1: 0.3
  pinky_q2: 0.3
open_q:
  thumb_q1: -1.0
  thumb_q2: 0.0
  index_q1: 0.0
  index_q2: 0.0
  middle_q1: 0.0
  middle_q2: 0.0
  ring_q1: 0.0
  ring_q2: 0.0
  pinky_q1: 0.0
  pinky_q2: 0.0
palm:
  link: base
  origin: [0.0, 0.025, 0.06]   # centre of the palm's front face [m]
  approach: [0.0, 1.0, 0.0]    # the fingers close towards +y
  up: [0.0, 0.0, 1.0]          # towards the fingers
spheres_per_link: 4
surface_points_per_link: 48
dof: 10
# Evaluation servos (`rigid evaluate`, docs/hands.md): one position servo per independent
# joint. Torque limits follow the GraspQP reference's own evaluation (its Isaac Lab drives)
# where it states them, else the hand's data sheet or its model's actuator ranges. kp is the
# stiffest that MuJoCo integrates stably on these light, armature-free finger links at a 2 ms
# step (kp 100, the reference's Isaac stiffness, diverges); with the 1 cm squeeze the servo
# saturates at the torque limit.
# Psyonic Ability: ~1 N m at the finger motors.
servo: {kp: 10.0, kv: 0.1, force_limit: 1.0}
