# Franka Emika Panda carrying the prunebot pruning shear in place of the Franka hand.
version: 1
name: panda_shear
description: Franka Panda arm (example-robot-data panda.urdf, hand removed) with an electric pruning shear on panda_link8.

arm:
  package: example-robot-data
  urdf: robots/panda_description/urdf/panda.urdf
  base_frame: panda_link0
  flange_frame: panda_link8   # the flange; the Franka hand and its finger joints are left out

tool:
  urdf: tools/pruning_shear.urdf
  tcp_frame: shear_tcp
  mount:                      # T_flange_mount: a 90 deg bracket, 60 mm off the flange, turned
    xyz: [0.0, 0.0, 0.06]     # -45 deg about z like the Franka hand: the shear points along the
    rpy: [1.570796, 0.0, 0.785398]   # hand's x axis, forward when the flange points down
  roll_symmetric: true

# Per joint: position [rad], velocity [rad/s], acceleration [rad/s^2], jerk [rad/s^3], home [rad].
joints:
  panda_joint1: {lower: -2.8973, upper: 2.8973, velocity: 2.1750, acceleration: 15.0, jerk: 7500.0, home: 0.0}
  panda_joint2: {lower: -1.7628, upper: 1.7628, velocity: 2.1750, acceleration: 7.5, jerk: 3750.0, home: -0.785398}
  panda_joint3: {lower: -2.8973, upper: 2.8973, velocity: 2.1750, acceleration: 10.0, jerk: 5000.0, home: 0.0}
  panda_joint4: {lower: -3.0718, upper: -0.0698, velocity: 2.1750, acceleration: 12.5, jerk: 6250.0, home: -2.356194}
  panda_joint5: {lower: -2.8973, upper: 2.8973, velocity: 2.6100, acceleration: 15.0, jerk: 7500.0, home: 0.0}
  panda_joint6: {lower: -0.0175, upper: 3.7525, velocity: 2.6100, acceleration: 20.0, jerk: 10000.0, home: 1.570796}
  panda_joint7: {lower: -2.8973, upper: 2.8973, velocity: 2.6100, acceleration: 20.0, jerk: 10000.0, home: 0.785398}

limit_sources:
  position: Franka Control Interface documentation, "Robot and interface specifications" (q_min, q_max).
  velocity: Franka Control Interface documentation, "Robot and interface specifications" (dq_max).
  acceleration: Franka Control Interface documentation, "Robot and interface specifications" (ddq_max).
  jerk: Franka Control Interface documentation, "Robot and interface specifications" (dddq_max).

camera_mount:                 # Intel RealSense D435 beside the shear, looking along the approach
  parent_frame: panda_link8
  transform:                  # T_flange_camera, OpenCV optical frame (x right, y down, z forward)
    xyz: [0.028284, -0.028284, 0.135]   # on the bracket, 75 mm beside the shear axis, tilted
    rpy: [1.820796, 0.0, 0.785398]      # 0.25 rad towards the TCP
