<?xml version="1.0"?>
<!--
  A Husky-like four-wheel skid-steer, written for wmrdyn as xacro from the robot's published figures
  (Clearpath Robotics): wheels of radius about 0.165 m (6.5 in) and 0.114 m wide, about 2.6 kg each,
  wheelbase about 0.512 m, track about 0.571 m, about 50 kg in all. These are APPROXIMATE published
  values, not measurements (check them before relying on them): the chassis is a uniform box of that
  size and the wheels solid cylinders. SI units.

  Frames (REP 103): base_footprint on the ground under the chassis centre, x forward, y left, z up.
  The wheels follow the Husky convention: no rotation, axis 0 1 0 (a positive rate drives forward).
  Each side's two wheels are geared together: in wmrdyn, coupled = [[front_left, rear_left], [front_right, rear_right]].

  It needs xacrodoc to expand (pip install 'wmrdyn[urdf]'):
    wmrdyn inspect package://wmrdyn/data/robots/husky.urdf.xacro
-->
<robot name="husky_like" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="wheel_radius" value="0.1651"/>
  <xacro:property name="wheel_width" value="0.1143"/>
  <xacro:property name="wheel_mass" value="2.637"/>
  <xacro:property name="wheelbase" value="0.512"/>
  <xacro:property name="track" value="0.5708"/>
  <xacro:property name="wheel_vertical_offset" value="0.03282"/>
  <xacro:property name="chassis_mass" value="39.5"/>
  <xacro:property name="chassis_x" value="0.99"/>
  <xacro:property name="chassis_y" value="0.67"/>
  <xacro:property name="chassis_z" value="0.24"/>

  <link name="base_footprint"/>

  <joint name="base_footprint_joint" type="fixed">
    <parent link="base_footprint"/>
    <child link="base_link"/>
    <origin xyz="0 0 ${wheel_radius - wheel_vertical_offset}" rpy="0 0 0"/>
  </joint>

  <link name="base_link">
    <collision>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><box size="${chassis_x} ${chassis_y} ${chassis_z}"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="${chassis_mass}"/>
      <!-- a uniform box: m (b^2 + c^2) / 12 -->
      <inertia ixx="${chassis_mass * (chassis_y**2 + chassis_z**2) / 12}" ixy="0" ixz="0"
               iyy="${chassis_mass * (chassis_x**2 + chassis_z**2) / 12}" iyz="0"
               izz="${chassis_mass * (chassis_x**2 + chassis_y**2) / 12}"/>
    </inertial>
  </link>

  <xacro:macro name="wheel" params="prefix x y">
    <joint name="${prefix}_wheel" type="continuous">
      <parent link="base_link"/>
      <child link="${prefix}_wheel_link"/>
      <origin xyz="${x} ${y} ${wheel_vertical_offset}" rpy="0 0 0"/>
      <axis xyz="0 1 0"/>
    </joint>
    <link name="${prefix}_wheel_link">
      <collision>
        <origin xyz="0 0 0" rpy="${pi / 2} 0 0"/>
        <geometry><cylinder radius="${wheel_radius}" length="${wheel_width}"/></geometry>
      </collision>
      <inertial>
        <mass value="${wheel_mass}"/>
        <!-- a solid cylinder along y: m R^2 / 2 about it, m (3 R^2 + L^2) / 12 across -->
        <inertia ixx="${wheel_mass * (3 * wheel_radius**2 + wheel_width**2) / 12}" ixy="0" ixz="0"
                 iyy="${wheel_mass * wheel_radius**2 / 2}" iyz="0"
                 izz="${wheel_mass * (3 * wheel_radius**2 + wheel_width**2) / 12}"/>
      </inertial>
    </link>
  </xacro:macro>

  <xacro:wheel prefix="front_left" x="${wheelbase / 2}" y="${track / 2}"/>
  <xacro:wheel prefix="front_right" x="${wheelbase / 2}" y="${-track / 2}"/>
  <xacro:wheel prefix="rear_left" x="${-wheelbase / 2}" y="${track / 2}"/>
  <xacro:wheel prefix="rear_right" x="${-wheelbase / 2}" y="${-track / 2}"/>
</robot>
