<?xml version="1.0"?>
<!-- A kinematic Franka Emika Panda (FER) arm with the Franka Hand's mount: joint origins from
     franka_description robots/fer/kinematics.yaml, limits from robots/fer/joint_limits.yaml
     (frankaemika/franka_description at b299b39, Apache License 2.0, Copyright 2023 Franka
     Robotics GmbH; LICENSE-panda-Apache.txt), the hand joint (rotated -45 degrees about the
     flange axis) as in its franka_hand.xacro for the Panda. No meshes, inertias or collision
     shapes: only what forward and inverse kinematics need. Link and joint names use the
     arm id "panda" (panda_link0 ... panda_hand, panda_joint1 ... panda_joint7). -->
<robot name="panda">
  <link name="panda_link0"/>
  <link name="panda_link1"/>
  <joint name="panda_joint1" type="revolute">
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <parent link="panda_link0"/>
    <child link="panda_link1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87.0"/>
  </joint>
  <link name="panda_link2"/>
  <joint name="panda_joint2" type="revolute">
    <origin xyz="0 0 0" rpy="-1.570796326794897 0 0"/>
    <parent link="panda_link1"/>
    <child link="panda_link2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" velocity="2.175" effort="87.0"/>
  </joint>
  <link name="panda_link3"/>
  <joint name="panda_joint3" type="revolute">
    <origin xyz="0 -0.316 0" rpy="1.570796326794897 0 0"/>
    <parent link="panda_link2"/>
    <child link="panda_link3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87.0"/>
  </joint>
  <link name="panda_link4"/>
  <joint name="panda_joint4" type="revolute">
    <origin xyz="0.0825 0 0" rpy="1.570796326794897 0 0"/>
    <parent link="panda_link3"/>
    <child link="panda_link4"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" velocity="2.175" effort="87.0"/>
  </joint>
  <link name="panda_link5"/>
  <joint name="panda_joint5" type="revolute">
    <origin xyz="-0.0825 0.384 0" rpy="-1.570796326794897 0 0"/>
    <parent link="panda_link4"/>
    <child link="panda_link5"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.61" effort="12.0"/>
  </joint>
  <link name="panda_link6"/>
  <joint name="panda_joint6" type="revolute">
    <origin xyz="0 0 0" rpy="1.570796326794897 0 0"/>
    <parent link="panda_link5"/>
    <child link="panda_link6"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" velocity="2.61" effort="12.0"/>
  </joint>
  <link name="panda_link7"/>
  <joint name="panda_joint7" type="revolute">
    <origin xyz="0.088 0 0" rpy="1.570796326794897 0 0"/>
    <parent link="panda_link6"/>
    <child link="panda_link7"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.61" effort="12.0"/>
  </joint>
  <link name="panda_link8"/>
  <joint name="panda_joint8" type="fixed">
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
    <parent link="panda_link7"/>
    <child link="panda_link8"/>
  </joint>
  <link name="panda_hand"/>
  <joint name="panda_hand_joint" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 -0.785398163397448"/>
    <parent link="panda_link8"/>
    <child link="panda_hand"/>
  </joint>
</robot>
