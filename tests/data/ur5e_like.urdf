<?xml version="1.0"?>
<!-- A UR5e-like 6-DoF arm for drake-singular's tests (not a Universal Robots file).
     Written for these tests from published numbers only:
       standard DH of the UR5e: d1 = 0.1625, a2 = -0.425, a3 = -0.3922, d4 = 0.1333,
       d5 = 0.0997, d6 = 0.0996 m; alpha = (pi/2, 0, 0, pi/2, -pi/2, 0); a1 = d2 = d3 = 0;
       link masses 3.761, 8.058, 2.846, 1.37, 1.3, 0.365 kg.
     Chosen here (simple, not published): each link a uniform solid cylinder on the
     segment from its joint to the next joint, COM at the segment midpoint; radii 0.06,
     0.054, 0.04, 0.035, 0.035, 0.035 m. Effort limits 150, 150, 150, 28, 28, 28 N m;
     velocity limits pi rad/s; position limits +-2 pi; no damping; no collision geometry.
     Frames: link i's frame is DH frame i-1 turned by q_i about its z (the joint axis);
     joint i+1 sits at Tz(d_i) Tx(a_i) Rx(alpha_i) in it. tool0: the flange, d6 along
     z of wrist_3_link (massless). Units: m, kg, rad, N m, rad/s. -->
<robot name="ur5e_like">
  <material name="grey"><color rgba="0.5 0.5 0.55 1"/></material>
  <material name="blue"><color rgba="0.2 0.45 0.75 1"/></material>
  <link name="base_link">
    <visual><origin xyz="0 0 0.03"/><geometry><cylinder radius="0.075" length="0.06"/></geometry><material name="grey"/></visual>
  </link>
  <link name="shoulder_link">
    <inertial><origin xyz="0 0 0.08125"/><mass value="3.761"/><inertia ixx="0.0116611" iyy="0.0116611" izz="0.0067698" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.08125" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.1625"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.066"/></geometry><material name="grey"/></visual>
  </link>
  <link name="upper_arm_link">
    <inertial><origin xyz="-0.2125 0 0"/><mass value="8.058"/><inertia ixx="0.0117486" iyy="0.127164" izz="0.127164" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="-0.2125 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.054" length="0.425"/></geometry><material name="blue"/></visual>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.0594"/></geometry><material name="blue"/></visual>
  </link>
  <link name="forearm_link">
    <inertial><origin xyz="-0.1961 0 0"/><mass value="2.846"/><inertia ixx="0.0022768" iyy="0.0376196" izz="0.0376196" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="-0.1961 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.04" length="0.3922"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.044"/></geometry><material name="grey"/></visual>
  </link>
  <link name="wrist_1_link">
    <inertial><origin xyz="0 0 0.06665"/><mass value="1.37"/><inertia ixx="0.00244818" iyy="0.00244818" izz="0.000839125" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.06665" rpy="0 0 0"/><geometry><cylinder radius="0.035" length="0.1333"/></geometry><material name="blue"/></visual>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.0385"/></geometry><material name="blue"/></visual>
  </link>
  <link name="wrist_2_link">
    <inertial><origin xyz="0 0 0.04985"/><mass value="1.3"/><inertia ixx="0.00147497" iyy="0.00147497" izz="0.00079625" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.04985" rpy="0 0 0"/><geometry><cylinder radius="0.035" length="0.0997"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.0385"/></geometry><material name="grey"/></visual>
  </link>
  <link name="wrist_3_link">
    <inertial><origin xyz="0 0 0.0498"/><mass value="0.365"/><inertia ixx="0.000413519" iyy="0.000413519" izz="0.000223563" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.0498" rpy="0 0 0"/><geometry><cylinder radius="0.035" length="0.0996"/></geometry><material name="blue"/></visual>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.0385"/></geometry><material name="blue"/></visual>
  </link>
  <link name="tool0">
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.01"/></geometry><material name="grey"/></visual>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/><child link="shoulder_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.141592653589793"/>
    <dynamics damping="0"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/><child link="upper_arm_link"/>
    <origin xyz="0 0 0.1625" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.141592653589793"/>
    <dynamics damping="0"/>
  </joint>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/><child link="forearm_link"/>
    <origin xyz="-0.425 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.141592653589793"/>
    <dynamics damping="0"/>
  </joint>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/><child link="wrist_1_link"/>
    <origin xyz="-0.3922 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.141592653589793"/>
    <dynamics damping="0"/>
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/><child link="wrist_2_link"/>
    <origin xyz="0 0 0.1333" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.141592653589793"/>
    <dynamics damping="0"/>
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/><child link="wrist_3_link"/>
    <origin xyz="0 0 0.0997" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.141592653589793"/>
    <dynamics damping="0"/>
  </joint>
  <joint name="flange" type="fixed">
    <parent link="wrist_3_link"/><child link="tool0"/>
    <origin xyz="0 0 0.0996" rpy="0 0 0"/>
  </joint>
  <transmission name="shoulder_pan_joint_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder_pan_joint"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="shoulder_pan_joint_motor"><hardwareInterface>EffortJointInterface</hardwareInterface></actuator>
  </transmission>
  <transmission name="shoulder_lift_joint_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder_lift_joint"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="shoulder_lift_joint_motor"><hardwareInterface>EffortJointInterface</hardwareInterface></actuator>
  </transmission>
  <transmission name="elbow_joint_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="elbow_joint"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="elbow_joint_motor"><hardwareInterface>EffortJointInterface</hardwareInterface></actuator>
  </transmission>
  <transmission name="wrist_1_joint_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_1_joint"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="wrist_1_joint_motor"><hardwareInterface>EffortJointInterface</hardwareInterface></actuator>
  </transmission>
  <transmission name="wrist_2_joint_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_2_joint"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="wrist_2_joint_motor"><hardwareInterface>EffortJointInterface</hardwareInterface></actuator>
  </transmission>
  <transmission name="wrist_3_joint_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_3_joint"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="wrist_3_joint_motor"><hardwareInterface>EffortJointInterface</hardwareInterface></actuator>
  </transmission>
</robot>
