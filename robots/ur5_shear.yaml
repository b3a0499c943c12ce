# Universal Robots UR5 (CB3) carrying the prunebot pruning shear.
version: 1
name: ur5_shear
description: UR5 arm (example-robot-data ur5_robot.urdf) with an electric pruning shear on tool0.

arm:
  package: example-robot-data
  urdf: robots/ur_description/urdf/ur5_robot.urdf
  base_frame: base_link     # the URDF base; UR's controller "base" frame is this rotated by pi about z
  flange_frame: tool0       # ISO 9409 flange, z out of the flange

tool:
  urdf: tools/pruning_shear.urdf
  tcp_frame: shear_tcp
  mount:                    # T_flange_mount: shear_mount on tool0
    xyz: [0.0, 0.0, 0.0]
    rpy: [0.0, 0.0, 0.0]
  roll_symmetric: true      # the jaws are mirror images about the blade plane's centre line

# Per joint: position [rad], velocity [rad/s], acceleration [rad/s^2], jerk [rad/s^3], home [rad].
joints:
  shoulder_pan_joint:  {lower: -6.283185, upper: 6.283185, velocity: 3.141593, acceleration: 5.0, jerk: 100.0, home: 0.0}
  shoulder_lift_joint: {lower: -6.283185, upper: 6.283185, velocity: 3.141593, acceleration: 5.0, jerk: 100.0, home: -1.9}
  elbow_joint:         {lower: -3.141593, upper: 3.141593, velocity: 3.141593, acceleration: 5.0, jerk: 100.0, home: 1.9}
  wrist_1_joint:       {lower: -6.283185, upper: 6.283185, velocity: 3.141593, acceleration: 5.0, jerk: 100.0, home: 0.0}
  wrist_2_joint:       {lower: -6.283185, upper: 6.283185, velocity: 3.141593, acceleration: 5.0, jerk: 100.0, home: 1.570796}
  wrist_3_joint:       {lower: -6.283185, upper: 6.283185, velocity: 3.141593, acceleration: 5.0, jerk: 100.0, home: 0.0}

limit_sources:
  position: >-
    UR5 technical specifications (Universal Robots, CB3): working range +-360 deg on every joint;
    the elbow is restricted to +-180 deg as in ur_description's ur5 model (self-collision).
  velocity: "UR5 technical specifications (CB3): maximum joint speed 180 deg/s on every joint."
  acceleration: >-
    Not in the UR data sheet (the controller limits torque, not acceleration); 5 rad/s^2 is the
    conservative value of Universal Robots' ur_moveit_config joint_limits.yaml.
  jerk: >-
    Not published by Universal Robots; 100 rad/s^3 (full acceleration in 50 ms) is prunebot's
    engineering choice for smooth, jerk-limited motion near the vine.

camera_mount:               # Intel RealSense D435 beside the shear, looking along the approach
  parent_frame: tool0
  transform:                # T_flange_camera, OpenCV optical frame (x right, y down, z forward)
    xyz: [0.0, -0.075, 0.04]
    rpy: [-0.25, 0.0, 0.0]
