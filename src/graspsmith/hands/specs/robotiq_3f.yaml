# Robotiq 3-Finger Adaptive Gripper, robosuite MJCF (no <compiler>: radians).
# The file ties each finger's joints 2 and 3 to joint 1 with fixed-tendon equalities
# (0.5 q1 + 0.5 q2 = 0, 0.5 q2 - q3 = 0) that contradict its own joint limits (all of
# q1, q2, q3 in [0, pi]): only q = 0 satisfies both, and MuJoCo settles far off both (we
# measured tendon violations of 0.2-0.4 rad). We drop those six equalities and treat the
# underactuated fingers' three phalanx joints as independent (they adapt to contact in the
# real gripper), with q1 limited to its actuator range and q2, q3 to a quarter turn.
# The scissor joint equality (palm_finger_2 = -palm_finger_1) is kept. 10 DoF.
# A simulator must add position servos for joints 2 and 3 (the file actuates joint 1 only).
name: robotiq_3f
description: Robotiq 3F (robosuite), 11 joints, 10 DoF (phalanges independent)
model: {package: robosuite, path: models/assets/grippers/robotiq_gripper_s.xml}
angle: radian
root_body: palm
drop_equalities: [middle12_cpl, middle23_cpl, finger2_12_cpl, finger2_23_cpl, finger1_12_cpl, finger1_23_cpl]
joint_limits:
  finger_1_joint_1: [0.0, 1.2217]
  finger_1_joint_2: [0.0, 1.5708]
  finger_1_joint_3: [-1.0, 0.8]
  finger_2_joint_1: [0.0, 1.2217]
  finger_2_joint_2: [0.0, 1.5708]
  finger_2_joint_3: [-1.0, 0.8]
  finger_middle_joint_1: [0.0, 1.2217]
  finger_middle_joint_2: [0.0, 1.5708]
  finger_middle_joint_3: [-1.0, 0.8]
contact_links:
  palm: 4
  finger_1_link_1: 6
  finger_1_link_2: 8
  finger_1_link_3: 12
  finger_2_link_1: 6
  finger_2_link_2: 8
  finger_2_link_3: 12
  finger_middle_link_1: 6
  finger_middle_link_2: 8
  finger_middle_link_3: 12
grasp_types:
  power: all
  precision: [finger_1_link_3, finger_2_link_3, finger_middle_link_3]
  pinch: [finger_1_link_3, finger_middle_link_3]
fingers:
  finger_1: [palm_finger_1_joint, finger_1_joint_1, finger_1_joint_2, finger_1_joint_3]
  finger_2: [finger_2_joint_1, finger_2_joint_2, finger_2_joint_3]
  middle: [finger_middle_joint_1, finger_middle_joint_2, finger_middle_joint_3]
default_q:
  finger_1_joint_1: 0.3
  finger_1_joint_2: 0.2
  finger_2_joint_1: 0.3
  finger_2_joint_2: 0.2
  finger_middle_joint_1: 0.3
  finger_middle_joint_2: 0.2
open_q:
  finger_1_joint_1: 0.0
  finger_1_joint_2: 0.0
  finger_2_joint_1: 0.0
  finger_2_joint_2: 0.0
  finger_middle_joint_1: 0.0
  finger_middle_joint_2: 0.0
palm:
  link: palm
  origin: [0.0, 0.03, 0.0]
  approach: [0.0, 1.0, 0.0]   # the fingers point along +y and close towards the palm axis
  up: [1.0, 0.0, 0.0]         # towards the middle (thumb-like) finger
spheres_per_link: 4
surface_points_per_link: 48
dof: 10
# Evaluation servos (`rigid evaluate`, docs/hands.md): one position servo per independent
# joint. Torque limits follow the GraspQP reference's own evaluation (its Isaac Lab drives)
# where it states them, else the hand's data sheet or its model's actuator ranges. kp is the
# stiffest that MuJoCo integrates stably on these light, armature-free finger links at a 2 ms
# step (kp 100, the reference's Isaac stiffness, diverges); with the 1 cm squeeze the servo
# saturates at the torque limit.
# Robotiq 3F: 2 N m per joint.
servo: {kp: 10.0, kv: 0.3, force_limit: 2.0}
