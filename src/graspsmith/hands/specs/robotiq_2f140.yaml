# Robotiq 2F-140 parallel gripper, robosuite MJCF (no <compiler>: its angles are radians,
# robosuite compiles it into a radian world). The file couples each finger's inner finger
# and inner knuckle to its outer knuckle by fixed-tendon equalities (read from the model);
# the two outer knuckles are driven by two actuators that robosuite commands
# symmetrically, which we make a coupling: right_outer_knuckle = -finger_joint. 1 DoF.
name: robotiq_2f140
description: Robotiq 2F-140 (robosuite), 6 joints, 1 DoF
model: {package: robosuite, path: models/assets/grippers/robotiq_gripper_140.xml}
angle: radian
root_body: right_gripper
contact_links:
  right_gripper: 4
  left_outer_knuckle: 4
  left_inner_finger: 16
  right_outer_knuckle: 4
  right_inner_finger: 16
grasp_types:
  power: all
  precision: [left_inner_finger, right_inner_finger]
  pinch: [left_inner_finger, right_inner_finger]
fingers:
  left: [finger_joint]
  right: [right_outer_knuckle_joint]
couplings:
  - {joint: right_outer_knuckle_joint, driver: finger_joint, polycoef: [0.0, -1.0]}
default_q: {finger_joint: 0.2}
open_q: {finger_joint: 0.0}
palm:
  link: right_gripper
  origin: [0.0, 0.0, -0.15]
  approach: [0.0, 0.0, -1.0]   # the fingers point along -z
  up: [0.0, 1.0, 0.0]
spheres_per_link: 4
surface_points_per_link: 48
dof: 1
# Evaluation servos (`rigid evaluate`, docs/hands.md): one position servo per independent
# joint. Torque limits follow the GraspQP reference's own evaluation (its Isaac Lab drives)
# where it states them, else the hand's data sheet or its model's actuator ranges. kp is the
# stiffest that MuJoCo integrates stably on these light, armature-free finger links at a 2 ms
# step (kp 100, the reference's Isaac stiffness, diverges); with the 1 cm squeeze the servo
# saturates at the torque limit.
# Robotiq grippers: driver-joint torques giving tens of N at the pads.
servo: {kp: 20.0, kv: 0.5, force_limit: 5.0}
