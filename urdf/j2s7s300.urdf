<?xml version="1.0"?>
<!-- Kinova Gen2 Jaco 7-DoF, spherical wrist, 3 fingers (j2s7s300), kinematics only.
     Written by ifrecon from the joint table of Kinova's kinova-ros description
     (kinova_description/urdf/j2s7s300.xacro), as listed in shared/robots/KINEMATICS.md.
     Continuous joints 1, 3, 5, 7; joints 2, 4, 6 limited to their self-collision ranges.
     Velocity limits: the Gen2 actuator ratings (0.628 rad/s joints 1-4, 0.838 rad/s 5-7).
     Visuals: the Gen2 meshes example-robot-data ships with its 6-DoF description for the
     base, shoulder, forearm and spherical-wrist links; cylinders for the two arm halves and
     the hand, whose 7-DoF meshes no installed package ships. -->
<robot name="j2s7s300">
  <link name="j2s7s300_link_base">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://example-robot-data/robots/kinova_description/meshes/base.dae"/></geometry></visual>
  </link>
  <link name="j2s7s300_link_1">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://example-robot-data/robots/kinova_description/meshes/shoulder.dae"/></geometry></visual>
  </link>
  <link name="j2s7s300_link_2">
    <visual><origin xyz="0 -0.10249999999999999 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.04" length="0.205"/></geometry></visual>
  </link>
  <link name="j2s7s300_link_3">
    <visual><origin xyz="0 0 -0.10249999999999999" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.205"/></geometry></visual>
  </link>
  <link name="j2s7s300_link_4">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://example-robot-data/robots/kinova_description/meshes/forearm.dae"/></geometry></visual>
  </link>
  <link name="j2s7s300_link_5">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://example-robot-data/robots/kinova_description/meshes/wrist_spherical_1.dae"/></geometry></visual>
  </link>
  <link name="j2s7s300_link_6">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://example-robot-data/robots/kinova_description/meshes/wrist_spherical_2.dae"/></geometry></visual>
  </link>
  <link name="j2s7s300_link_7">
    <visual><origin xyz="0 0 -0.080000000000000002" rpy="0 0 0"/><geometry><cylinder radius="0.035" length="0.16"/></geometry></visual>
  </link>
  <link name="j2s7s300_end_effector">
  </link>
  <joint name="j2s7s300_joint_1" type="continuous">
    <parent link="j2s7s300_link_base"/><child link="j2s7s300_link_1"/>
    <origin xyz="0 0 0.15675" rpy="0 3.1415926535897931 0"/><axis xyz="0 0 1"/>
    <limit effort="40" velocity="0.628"/>
  </joint>
  <joint name="j2s7s300_joint_2" type="revolute">
    <parent link="j2s7s300_link_1"/><child link="j2s7s300_link_2"/>
    <origin xyz="0 0.0016000000000000001 -0.11874999999999999" rpy="-1.5707963267948966 0 3.1415926535897931"/><axis xyz="0 0 1"/>
    <limit lower="0.82030474843733492" upper="5.4628805587422518" effort="40" velocity="0.628"/>
  </joint>
  <joint name="j2s7s300_joint_3" type="continuous">
    <parent link="j2s7s300_link_2"/><child link="j2s7s300_link_3"/>
    <origin xyz="0 -0.20499999999999999 0" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit effort="40" velocity="0.628"/>
  </joint>
  <joint name="j2s7s300_joint_4" type="revolute">
    <parent link="j2s7s300_link_3"/><child link="j2s7s300_link_4"/>
    <origin xyz="0 0 -0.20499999999999999" rpy="1.5707963267948966 0 3.1415926535897931"/><axis xyz="0 0 1"/>
    <limit lower="0.52359877559829882" upper="5.7595865315812871" effort="40" velocity="0.628"/>
  </joint>
  <joint name="j2s7s300_joint_5" type="continuous">
    <parent link="j2s7s300_link_4"/><child link="j2s7s300_link_5"/>
    <origin xyz="0 0.20730000000000001 -0.0114" rpy="-1.5707963267948966 0 3.1415926535897931"/><axis xyz="0 0 1"/>
    <limit effort="40" velocity="0.838"/>
  </joint>
  <joint name="j2s7s300_joint_6" type="revolute">
    <parent link="j2s7s300_link_5"/><child link="j2s7s300_link_6"/>
    <origin xyz="0 0 -0.10375" rpy="1.5707963267948966 0 3.1415926535897931"/><axis xyz="0 0 1"/>
    <limit lower="1.1344640137963142" upper="5.1487212933832724" effort="40" velocity="0.838"/>
  </joint>
  <joint name="j2s7s300_joint_7" type="continuous">
    <parent link="j2s7s300_link_6"/><child link="j2s7s300_link_7"/>
    <origin xyz="0 0.10375 0" rpy="-1.5707963267948966 0 3.1415926535897931"/><axis xyz="0 0 1"/>
    <limit effort="40" velocity="0.838"/>
  </joint>
  <joint name="j2s7s300_joint_end_effector" type="fixed">
    <parent link="j2s7s300_link_7"/><child link="j2s7s300_end_effector"/>
    <origin xyz="0 0 -0.16" rpy="3.1415926535897931 0 1.5707963267948966"/>
  </joint>
</robot>
