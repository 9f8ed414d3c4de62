<?xml version="1.0"?>
<!-- A 3R planar arm moving in the horizontal x-y plane (all joint axes along world z),
     so gravity does no work on its motion. Links are uniform slender boxes.
     Lengths 0.6, 0.5, 0.4 m; masses 2.0, 1.5, 1.0 kg; about the COM
     Izz = m (l^2 + w^2) / 12 with width w = 0.05 m. The operational point is the
     origin of body "ee" at the tip of link3. See BUILD_NOTES.md. -->
<robot name="planar_3r">
  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="blue"><color rgba="0.25 0.4 0.75 1"/></material>
  <material name="orange"><color rgba="0.9 0.5 0.1 1"/></material>
  <link name="base">
    <visual><geometry><cylinder radius="0.06" length="0.04"/></geometry><material name="grey"/></visual>
  </link>
  <link name="link1">
    <inertial><origin xyz="0.3 0 0"/><mass value="2.0"/>
      <inertia ixx="0.000833333333333333" iyy="0.0604166666666667" izz="0.0604166666666667" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.3 0 0"/><geometry><box size="0.6 0.05 0.05"/></geometry><material name="blue"/></visual>
  </link>
  <link name="link2">
    <inertial><origin xyz="0.25 0 0"/><mass value="1.5"/>
      <inertia ixx="0.000625" iyy="0.03156250" izz="0.03156250" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.25 0 0.05"/><geometry><box size="0.5 0.05 0.05"/></geometry><material name="grey"/></visual>
  </link>
  <link name="link3">
    <inertial><origin xyz="0.2 0 0"/><mass value="1.0"/>
      <inertia ixx="0.000416666666666667" iyy="0.0135416666666667" izz="0.0135416666666667" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.2 0 0.1"/><geometry><box size="0.4 0.05 0.05"/></geometry><material name="blue"/></visual>
  </link>
  <link name="ee">
    <visual><origin xyz="0 0 0.1"/><geometry><sphere radius="0.03"/></geometry><material name="orange"/></visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/><child link="link1"/><origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.14159265358979" upper="3.14159265358979" effort="100"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/><origin xyz="0.6 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.14159265358979" upper="3.14159265358979" effort="60"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/><child link="link3"/><origin xyz="0.5 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.14159265358979" upper="3.14159265358979" effort="30"/>
  </joint>
  <joint name="ee_weld" type="fixed">
    <parent link="link3"/><child link="ee"/><origin xyz="0.4 0 0"/>
  </joint>
  <transmission name="transmission1"><type>transmission_interface/SimpleTransmission</type>
    <joint name="joint1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor1"/></transmission>
  <transmission name="transmission2"><type>transmission_interface/SimpleTransmission</type>
    <joint name="joint2"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor2"/></transmission>
  <transmission name="transmission3"><type>transmission_interface/SimpleTransmission</type>
    <joint name="joint3"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor3"/></transmission>
</robot>
