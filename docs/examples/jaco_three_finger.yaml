# Kinova Jaco three-finger gripper, as robosuite 1.5 ships it (not bundled with graspsmith).
# Three underactuated fingers, each a proximal and a distal joint. The file ties them with
# tendon equalities that hold the distal joint 1.6 rad below the proximal one (the joints'
# `ref` values), outside the distal range [0, 2]: they are dropped and replaced by
# "distal = proximal", so the hand has 3 DoF (one per finger). docs/hands.md walks through
# every field of this file.
name: jaco_three_finger
description: Kinova Jaco three-finger gripper (robosuite 1.5 MJCF), 6 joints, 3 DoF
model: {package: robosuite, path: models/assets/grippers/jaco_three_finger_gripper.xml}
angle: radian                 # robosuite grippers carry no <compiler>; their angles are radians
root_body: right_gripper
contact_links:
  palm: 8
  thumb_proximal: 6
  thumb_distal: 8
  index_proximal: 6
  index_distal: 8
  pinky_proximal: 6
  pinky_distal: 8
grasp_types:
  power: all
  precision: [thumb_distal, index_distal, pinky_distal]
  pinch: [thumb_distal, index_distal]
fingers:
  thumb: [joint_thumb]
  index: [joint_index]
  pinky: [joint_pinky]
drop_equalities: [thumb_cpl, index_12_cpl, pinky_12_cpl]
couplings:
  - {joint: joint_thumb_distal, driver: joint_thumb, polycoef: [0.0, 1.0]}
  - {joint: joint_index_distal, driver: joint_index, polycoef: [0.0, 1.0]}
  - {joint: joint_pinky_distal, driver: joint_pinky, polycoef: [0.0, 1.0]}
default_q: {joint_thumb: 0.3, joint_index: 0.3, joint_pinky: 0.3}
open_q: {joint_thumb: 0.0, joint_index: 0.0, joint_pinky: 0.0}
palm:
  link: right_gripper
  origin: [0.0, 0.0, 0.11]    # the palm face, where the fingers start [m]
  approach: [0.0, 0.0, 1.0]   # the fingers point along +z
  up: [0.0, 1.0, 0.0]         # towards the index and pinky fingers, away from the thumb
dof: 3
# The model's own actuators: kp 20, +-0.3 N m per finger. We keep their torque and use the
# stiffness that MuJoCo integrates stably on these light links at a 2 ms step.
servo: {kp: 10.0, kv: 0.1, force_limit: 0.3}
