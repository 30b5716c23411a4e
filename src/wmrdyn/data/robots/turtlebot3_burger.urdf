<?xml version="1.0"?>
<!--
  A TurtleBot3-Burger-like differential drive with a ball caster, written for wmrdyn from the robot's
  published dimensions and masses (ROBOTIS e-Manual): wheel radius 0.033 m, wheel separation 0.160 m,
  a body of about 0.83 kg, wheels of about 0.03 kg, a LiDAR on top, about 1 kg in all, and a ball
  caster behind the axle. These are APPROXIMATE published values, not measurements: the inertia
  tensors are those of simple solids (boxes and cylinders) of those masses and sizes. SI units.

  Frames (REP 103): base_footprint on the ground under the axle centre, x forward, y left, z up.
  The wheels follow the TurtleBot3 convention: rpy = (-pi/2, 0, 0) and axis 0 0 1, so that the axle
  points along +y of the base and a positive joint rate drives the robot forward.

  wmrdyn: wmrdyn inspect package://wmrdyn/data/robots/turtlebot3_burger.urdf
-->
<robot name="turtlebot3_burger_like">
  <link name="base_footprint"/>

  <joint name="base_joint" type="fixed">
    <parent link="base_footprint"/>
    <child link="base_link"/>
    <origin xyz="0 0 0.010" rpy="0 0 0"/>
  </joint>

  <!-- the body: about 0.83 kg, its centre of mass behind the axle (the caster carries part of it) -->
  <link name="base_link">
    <visual>
      <origin xyz="-0.032 0 0.070" rpy="0 0 0"/>
      <geometry><box size="0.140 0.140 0.143"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.032 0 0.070" rpy="0 0 0"/>
      <geometry><box size="0.140 0.140 0.143"/></geometry>
    </collision>
    <inertial>
      <origin xyz="-0.032 0 0.070" rpy="0 0 0"/>
      <mass value="0.825"/>
      <!-- a 0.14 x 0.14 x 0.143 m box: m (b^2 + c^2) / 12 -->
      <inertia ixx="2.7536e-03" ixy="0" ixz="0" iyy="2.7536e-03" iyz="0" izz="2.6950e-03"/>
    </inertial>
  </link>

  <!-- wheels: radius 0.033 m, 0.018 m wide, 0.080 m either side of the centre (separation 0.160 m) -->
  <joint name="wheel_left_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_left_link"/>
    <origin xyz="0 0.080 0.023" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>

  <link name="wheel_left_link">
    <visual>
      <geometry><cylinder length="0.018" radius="0.033"/></geometry>
    </visual>
    <collision>
      <geometry><cylinder length="0.018" radius="0.033"/></geometry>
    </collision>
    <inertial>
      <mass value="0.0285"/>
      <!-- a solid cylinder: m (3 R^2 + L^2) / 12 across, m R^2 / 2 about its axis (z) -->
      <inertia ixx="8.5286e-06" ixy="0" ixz="0" iyy="8.5286e-06" iyz="0" izz="1.5518e-05"/>
    </inertial>
  </link>

  <joint name="wheel_right_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_right_link"/>
    <origin xyz="0 -0.080 0.023" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>

  <link name="wheel_right_link">
    <visual>
      <geometry><cylinder length="0.018" radius="0.033"/></geometry>
    </visual>
    <collision>
      <geometry><cylinder length="0.018" radius="0.033"/></geometry>
    </collision>
    <inertial>
      <mass value="0.0285"/>
      <inertia ixx="8.5286e-06" ixy="0" ixz="0" iyy="8.5286e-06" iyz="0" izz="1.5518e-05"/>
    </inertial>
  </link>

  <!-- the ball caster, 0.081 m behind the axle: a sphere that touches the ground -->
  <joint name="caster_back_joint" type="fixed">
    <parent link="base_link"/>
    <child link="caster_back_link"/>
    <origin xyz="-0.081 0 -0.004" rpy="0 0 0"/>
  </joint>

  <link name="caster_back_link">
    <collision>
      <geometry><sphere radius="0.006"/></geometry>
    </collision>
    <inertial>
      <mass value="0.005"/>
      <!-- a solid sphere: 2 m r^2 / 5 -->
      <inertia ixx="7.2e-08" ixy="0" ixz="0" iyy="7.2e-08" iyz="0" izz="7.2e-08"/>
    </inertial>
  </link>

  <!-- the LiDAR on top, about 0.11 kg -->
  <joint name="scan_joint" type="fixed">
    <parent link="base_link"/>
    <child link="base_scan"/>
    <origin xyz="-0.032 0 0.172" rpy="0 0 0"/>
  </joint>

  <link name="base_scan">
    <collision>
      <origin xyz="0.015 0 -0.0065" rpy="0 0 0"/>
      <geometry><cylinder length="0.0315" radius="0.055"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.015 0 -0.0065" rpy="0 0 0"/>
      <mass value="0.114"/>
      <!-- a cylinder of radius 0.055 m, 0.0315 m tall -->
      <inertia ixx="9.5638e-05" ixy="0" ixz="0" iyy="9.5638e-05" iyz="0" izz="1.7243e-04"/>
    </inertial>
  </link>

  <!-- the IMU: a frame without mass -->
  <joint name="imu_joint" type="fixed">
    <parent link="base_link"/>
    <child link="imu_link"/>
    <origin xyz="-0.032 0 0.068" rpy="0 0 0"/>
  </joint>

  <link name="imu_link"/>
</robot>
