<?xml version="1.0"?>
<!-- PUMA 560, standard DH geometry and joint zeros of Corke's Robotics Toolbox;
     dynamics of Armstrong, Khatib & Burdick (1986) as in the toolbox (Corke &
     Armstrong-Helouvry 1994). Units: m, kg, rad, N m.
     Body frame of link i: DH frame i-1 rotated by q_i about z_{i-1}; DH frame i is
     that frame times Tz(d_i) Tx(a_i) Rx(alpha_i). Inertial origins below are the
     link COMs given in DH frame i, with axes parallel to DH frame i.
     link6 origin = DH frame 6 = the wrist centre (d5 = d6 = a5 = a6 = 0).
     Repairs (see BUILD_NOTES.md): link1 has mass 1e-3 kg and Ixx = Izz = 0.35
     (published: m = 0, only Iyy = 0.35); link3 Izz = 0.020 (published 0.0125,
     which violates the triangle inequality). Joint damping = table B*G^2 (joint side);
     drake_singular.add_puma560(friction=False) zeroes it. -->
<robot name="puma560" xmlns:drake="http://drake.mit.edu">
  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="blue"><color rgba="0.25 0.4 0.75 1"/></material>
  <material name="dark"><color rgba="0.2 0.2 0.2 1"/></material>
  <link name="base">
    <inertial><origin xyz="0 0 0.3"/><mass value="20"/><inertia ixx="1" iyy="1" izz="0.2" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.3"/><geometry><cylinder radius="0.09" length="0.6"/></geometry><material name="dark"/></visual>
    <visual><origin xyz="0 0 0.01"/><geometry><cylinder radius="0.2" length="0.02"/></geometry><material name="dark"/></visual>
  </link>
  <link name="link1">
    <inertial><origin xyz="0 0 0.6718" rpy="1.5707963267948966 0 0"/><mass value="0.001"/><inertia ixx="0.35" iyy="0.35" izz="0.35" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.6318"/><geometry><cylinder radius="0.08" length="0.08"/></geometry><material name="grey"/></visual>
  </link>
  <link name="link2">
    <inertial><origin xyz="0.068 0.006 0.2275" rpy="0 0 0"/><mass value="17.4"/><inertia ixx="0.13" iyy="0.524" izz="0.539" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.2159 0 0"/><geometry><box size="0.52 0.12 0.16"/></geometry><material name="blue"/></visual>
    <visual><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.09" length="0.2"/></geometry><material name="grey"/></visual>
  </link>
  <link name="link3">
    <inertial><origin xyz="0 0.07 0.16415" rpy="-1.5707963267948966 0 0"/><mass value="4.8"/><inertia ixx="0.066" iyy="0.086" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.15005"/><geometry><cylinder radius="0.07" length="0.12"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0.0203 0.2159 0.15005" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.05" length="0.36"/></geometry><material name="blue"/></visual>
  </link>
  <link name="link4">
    <inertial><origin xyz="0 0 0.45080000000000003" rpy="1.5707963267948966 0 0"/><mass value="0.82"/><inertia ixx="0.0018" iyy="0.0013" izz="0.0018" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.08"/></geometry><material name="grey"/></visual>
  </link>
  <link name="link5">
    <inertial><origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/><mass value="0.34"/><inertia ixx="0.0003" iyy="0.0004" izz="0.0003" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.045"/></geometry><material name="grey"/></visual>
  </link>
  <link name="link6">
    <inertial><origin xyz="0 0 0.032" rpy="0 0 0"/><mass value="0.09"/><inertia ixx="0.00015" iyy="0.00015" izz="4e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.04"/><geometry><cylinder radius="0.03" length="0.06"/></geometry><material name="dark"/></visual>
    <visual><origin xyz="0.03 0 0.08"/><geometry><box size="0.02 0.02 0.03"/></geometry><material name="dark"/></visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.792526803190927" upper="2.792526803190927" effort="97.6"/>
    <dynamics damping="5.8018217679508"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.6718" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.7853981633974483" upper="3.9269908169872414" effort="186.4"/>
    <dynamics damping="9.496868641825001"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0.4318 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.9269908169872414" upper="0.7853981633974483" effort="89.4"/>
    <dynamics damping="3.9804259903721997"/>
  </joint>
  <joint name="joint4" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0.0203 0 0.15005" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.9198621771937625" upper="2.9670597283903604" effort="24.2"/>
    <dynamics damping="0.41164522969715195"/>
  </joint>
  <joint name="joint5" type="revolute">
    <parent link="link4"/><child link="link5"/>
    <origin xyz="0 0 0.4318" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.7453292519943295" upper="1.7453292519943295" effort="20.1"/>
    <dynamics damping="0.42728302093540005"/>
  </joint>
  <joint name="joint6" type="revolute">
    <parent link="link5"/><child link="link6"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-4.642575810304916" upper="4.642575810304916" effort="21.3"/>
    <dynamics damping="0.2158232532732"/>
  </joint>
  <transmission name="transmission1">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor1">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
      <drake:rotor_inertia value="0.0002"/>
      <drake:gear_ratio value="62.6111"/>
    </actuator>
  </transmission>
  <transmission name="transmission2">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint2"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor2">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
      <drake:rotor_inertia value="0.0002"/>
      <drake:gear_ratio value="107.815"/>
    </actuator>
  </transmission>
  <transmission name="transmission3">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint3"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor3">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
      <drake:rotor_inertia value="0.0002"/>
      <drake:gear_ratio value="53.7063"/>
    </actuator>
  </transmission>
  <transmission name="transmission4">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint4"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor4">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
      <drake:rotor_inertia value="3.3e-05"/>
      <drake:gear_ratio value="76.0364"/>
    </actuator>
  </transmission>
  <transmission name="transmission5">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint5"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor5">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
      <drake:rotor_inertia value="3.3e-05"/>
      <drake:gear_ratio value="71.923"/>
    </actuator>
  </transmission>
  <transmission name="transmission6">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint6"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="motor6">
      <hardwareInterface>EffortJointInterface</hardwareInterface>
      <drake:rotor_inertia value="3.3e-05"/>
      <drake:gear_ratio value="76.686"/>
    </actuator>
  </transmission>
</robot>
