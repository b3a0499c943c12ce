<?xml version="1.0"?>
<!--
  Electric pruning shear for robot mounting (prunebot). Simple collision geometry only:
  a body box and two open jaws. Frames follow prunebot's TCP convention:
    shear_mount: the tool's mounting face, bolted to the arm flange (through the robot YAML's mount
                 transform); +z points away from the flange.
    shear_tcp:   where the cane sits at the moment of the cut, between the open jaws.
                 +z is the approach direction (into the vine), the blade closes along x and the
                 blade-plane normal (the cane axis at the cut) is +-y.
  Dimensions: body 60 x 50 x 160 mm; jaws 74 mm long, open 30 mm at the TCP, like a typical
  electric pruning shear (25-35 mm jaw opening).
-->
<robot name="pruning_shear">
  <material name="shear_body_grey"><color rgba="0.25 0.25 0.28 1.0"/></material>
  <material name="shear_blade_steel"><color rgba="0.75 0.75 0.78 1.0"/></material>

  <!-- Masses: an electric pruning shear of about 1.2 kg (simulation only; the planner is
       kinematic). Frame links carry a negligible inertia so simulators need not invent one. -->
  <link name="shear_mount">
    <inertial><mass value="0.001"/><inertia ixx="1e-9" ixy="0" ixz="0" iyy="1e-9" iyz="0" izz="1e-9"/></inertial>
  </link>

  <link name="shear_body">
    <inertial>
      <origin xyz="0 0 0.08" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.00234" ixy="0" ixz="0" iyy="0.00243" iyz="0" izz="0.000508"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.08" rpy="0 0 0"/>
      <geometry><box size="0.06 0.05 0.16"/></geometry>
      <material name="shear_body_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.08" rpy="0 0 0"/>
      <geometry><box size="0.06 0.05 0.16"/></geometry>
    </collision>
  </link>
  <joint name="shear_body_joint" type="fixed">
    <parent link="shear_mount"/>
    <child link="shear_body"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <!-- Jaws: boxes 8 mm (x) x 12 mm (y, blade thickness) x 74 mm (z), pivoting at z = 0.16 m and
       spread by +-18 degrees about y, so their inner faces are 30 mm apart at z = 0.20 m. -->
  <link name="shear_blade">
    <inertial>
      <mass value="0.1"/>
      <inertia ixx="4.7e-5" ixy="0" ixz="0" iyy="4.6e-5" iyz="0" izz="1.7e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.008 0.012 0.074"/></geometry>
      <material name="shear_blade_steel"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.008 0.012 0.074"/></geometry>
    </collision>
  </link>
  <joint name="shear_blade_joint" type="fixed">
    <parent link="shear_body"/>
    <child link="shear_blade"/>
    <origin xyz="0.0174 0 0.195" rpy="0 0.3142 0"/>
  </joint>

  <link name="shear_anvil">
    <inertial>
      <mass value="0.1"/>
      <inertia ixx="4.7e-5" ixy="0" ixz="0" iyy="4.6e-5" iyz="0" izz="1.7e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.008 0.012 0.074"/></geometry>
      <material name="shear_blade_steel"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.008 0.012 0.074"/></geometry>
    </collision>
  </link>
  <joint name="shear_anvil_joint" type="fixed">
    <parent link="shear_body"/>
    <child link="shear_anvil"/>
    <origin xyz="-0.0174 0 0.195" rpy="0 -0.3142 0"/>
  </joint>

  <link name="shear_tcp">
    <inertial><mass value="0.001"/><inertia ixx="1e-9" ixy="0" ixz="0" iyy="1e-9" iyz="0" izz="1e-9"/></inertial>
  </link>
  <joint name="shear_tcp_joint" type="fixed">
    <parent link="shear_mount"/>
    <child link="shear_tcp"/>
    <origin xyz="0 0 0.20" rpy="0 0 0"/>
  </joint>
</robot>
