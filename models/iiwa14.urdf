<?xml version="1.0"?>
<!-- KUKA LBR iiwa 14 R820, for drake-singular (issue 14: a 7-DoF arm).
     Source: Drake, manipulation/models/iiwa_description/urdf/iiwa14_primitive_collision.urdf
     (repository RobotLocomotion/drake, file version at commit
     007f5fc9322b48985b40574638e0e6b5697668f7), itself derived from iiwa_stack
     (SHA 2fa5bd5). BSD licensed; notices in models/LICENSE-iiwa14.txt.
     Copied from the source, unchanged: joint origins and axes, joint position limits,
     velocity limits, effort limits, drake:acceleration limits, link masses, COMs and
     inertias. Units: m, kg, rad, N m, rad/s, rad/s^2.
     Changed:
       * base = the source's `base` and `iiwa_link_0` merged (they are joined by an
         identity fixed joint): `base` carries iiwa_link_0's inertial (5 kg).
       * visual geometry: cylinders and spheres approximating each link (no meshes);
         no collision geometry; no Gazebo elements.
       * joint damping 0 (source: 0.5 N m s/rad on every joint).
       * transmissions: EffortJointInterface, no rotor inertia or gear ratio (the
         source declares none).
       * ee: a massless link fixed to iiwa_link_7 at the flange, 0.045 m along z7,
         axes parallel to iiwa_link_7 (the source's iiwa_link_ee_kuka; the source's
         iiwa_link_ee / tool0 is the same point rotated by -pi/2 about y).
     At q = 0 the arm is straight up and ee is at z = 0.1575 + 0.2025 + 0.2045
     + 0.2155 + 0.1845 + 0.2155 + 0.081 + 0.045 = 1.306 m. -->
<robot name="iiwa14" xmlns:drake="http://drake.mit.edu">
  <material name="grey"><color rgba="0.4 0.4 0.4 1"/></material>
  <material name="orange"><color rgba="1.0 0.42 0.04 1"/></material>
  <material name="silver"><color rgba="0.6 0.6 0.6 1"/></material>

  <link name="base">
    <inertial><origin xyz="-0.1 0 0.07"/><mass value="5"/><inertia ixx="0.05" iyy="0.06" izz="0.03" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.075"/><geometry><cylinder radius="0.09" length="0.15"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="-0.04 0 0.01"/><geometry><box size="0.26 0.2 0.02"/></geometry><material name="grey"/></visual>
  </link>
  <link name="iiwa_link_1">
    <inertial><origin xyz="0 -0.03 0.12"/><mass value="5.76"/><inertia ixx="0.033" iyy="0.0333" izz="0.0123" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.08"/><geometry><cylinder radius="0.075" length="0.16"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0 -0.01 0.2025" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.075" length="0.14"/></geometry><material name="grey"/></visual>
  </link>
  <link name="iiwa_link_2">
    <inertial><origin xyz="0.0003 0.059 0.042"/><mass value="6.35"/><inertia ixx="0.0305" iyy="0.0304" izz="0.011" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.08"/></geometry><material name="orange"/></visual>
    <visual><origin xyz="0 0.1 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.07" length="0.2"/></geometry><material name="orange"/></visual>
  </link>
  <link name="iiwa_link_3">
    <inertial><origin xyz="0 0.03 0.13"/><mass value="3.5"/><inertia ixx="0.025" iyy="0.0238" izz="0.0076" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.09"/><geometry><cylinder radius="0.07" length="0.18"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.072" length="0.02"/></geometry><material name="silver"/></visual>
    <visual><origin xyz="0 0.01 0.2155" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.07" length="0.12"/></geometry><material name="grey"/></visual>
  </link>
  <link name="iiwa_link_4">
    <inertial><origin xyz="0 0.067 0.034"/><mass value="3.5"/><inertia ixx="0.017" iyy="0.0164" izz="0.006" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.075"/></geometry><material name="orange"/></visual>
    <visual><origin xyz="0 0.09 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.065" length="0.18"/></geometry><material name="orange"/></visual>
  </link>
  <link name="iiwa_link_5">
    <inertial><origin xyz="0.0001 0.021 0.076"/><mass value="3.5"/><inertia ixx="0.01" iyy="0.0087" izz="0.00449" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.08"/><geometry><cylinder radius="0.065" length="0.16"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0 0 0.04"/><geometry><cylinder radius="0.067" length="0.02"/></geometry><material name="silver"/></visual>
    <visual><origin xyz="0 0.01 0.2155" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.06" length="0.11"/></geometry><material name="grey"/></visual>
  </link>
  <link name="iiwa_link_6">
    <inertial><origin xyz="0 0.0006 0.0004"/><mass value="1.8"/><inertia ixx="0.0049" iyy="0.0047" izz="0.0036" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.07"/></geometry><material name="orange"/></visual>
    <visual><origin xyz="0 0.04 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.055" length="0.08"/></geometry><material name="orange"/></visual>
  </link>
  <link name="iiwa_link_7">
    <inertial><origin xyz="0 0 0.02"/><mass value="1.2"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.0225"/><geometry><cylinder radius="0.045" length="0.045"/></geometry><material name="grey"/></visual>
  </link>
  <link name="ee">
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.01"/></geometry><material name="silver"/></visual>
  </link>

  <joint name="iiwa_joint_1" type="revolute">
    <parent link="base"/><child link="iiwa_link_1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.96705972839" upper="2.96705972839" effort="320" velocity="1.4835298641951802" drake:acceleration="8.57"/>
    <dynamics damping="0"/>
  </joint>
  <joint name="iiwa_joint_2" type="revolute">
    <parent link="iiwa_link_1"/><child link="iiwa_link_2"/>
    <origin xyz="0 0 0.2025" rpy="1.570796326794897 0 3.141592653589793"/><axis xyz="0 0 1"/>
    <limit lower="-2.09439510239" upper="2.09439510239" effort="320" velocity="1.4835298641951802" drake:acceleration="8.57"/>
    <dynamics damping="0"/>
  </joint>
  <joint name="iiwa_joint_3" type="revolute">
    <parent link="iiwa_link_2"/><child link="iiwa_link_3"/>
    <origin xyz="0 0.2045 0" rpy="1.570796326794897 0 3.141592653589793"/><axis xyz="0 0 1"/>
    <limit lower="-2.96705972839" upper="2.96705972839" effort="176" velocity="1.7453292519943295" drake:acceleration="8.74"/>
    <dynamics damping="0"/>
  </joint>
  <joint name="iiwa_joint_4" type="revolute">
    <parent link="iiwa_link_3"/><child link="iiwa_link_4"/>
    <origin xyz="0 0 0.2155" rpy="1.570796326794897 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.09439510239" upper="2.09439510239" effort="176" velocity="1.3089969389957472" drake:acceleration="11.36"/>
    <dynamics damping="0"/>
  </joint>
  <joint name="iiwa_joint_5" type="revolute">
    <parent link="iiwa_link_4"/><child link="iiwa_link_5"/>
    <origin xyz="0 0.1845 0" rpy="-1.570796326794897 3.141592653589793 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.96705972839" upper="2.96705972839" effort="110" velocity="2.2689280275926285" drake:acceleration="12.23"/>
    <dynamics damping="0"/>
  </joint>
  <joint name="iiwa_joint_6" type="revolute">
    <parent link="iiwa_link_5"/><child link="iiwa_link_6"/>
    <origin xyz="0 0 0.2155" rpy="1.570796326794897 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.09439510239" upper="2.09439510239" effort="40" velocity="2.356194490192345" drake:acceleration="15.72"/>
    <dynamics damping="0"/>
  </joint>
  <joint name="iiwa_joint_7" type="revolute">
    <parent link="iiwa_link_6"/><child link="iiwa_link_7"/>
    <origin xyz="0 0.081 0" rpy="-1.570796326794897 3.141592653589793 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.05432619099" upper="3.05432619099" effort="40" velocity="2.356194490192345" drake:acceleration="15.72"/>
    <dynamics damping="0"/>
  </joint>
  <joint name="iiwa_joint_ee" type="fixed">
    <parent link="iiwa_link_7"/><child link="ee"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
  </joint>
  <transmission name="iiwa_tran_1">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="iiwa_motor_1"><hardwareInterface>EffortJointInterface</hardwareInterface></actuator>
  </transmission>
  <transmission name="iiwa_tran_2">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_2"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="iiwa_motor_2"><hardwareInterface>EffortJointInterface</hardwareInterface></actuator>
  </transmission>
  <transmission name="iiwa_tran_3">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_3"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="iiwa_motor_3"><hardwareInterface>EffortJointInterface</hardwareInterface></actuator>
  </transmission>
  <transmission name="iiwa_tran_4">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_4"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="iiwa_motor_4"><hardwareInterface>EffortJointInterface</hardwareInterface></actuator>
  </transmission>
  <transmission name="iiwa_tran_5">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_5"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="iiwa_motor_5"><hardwareInterface>EffortJointInterface</hardwareInterface></actuator>
  </transmission>
  <transmission name="iiwa_tran_6">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_6"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="iiwa_motor_6"><hardwareInterface>EffortJointInterface</hardwareInterface></actuator>
  </transmission>
  <transmission name="iiwa_tran_7">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_7"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="iiwa_motor_7"><hardwareInterface>EffortJointInterface</hardwareInterface></actuator>
  </transmission>
</robot>
