<?xml version="1.0"?>
<!--
  Kinematic model of Rethink Robotics Baxter: both arms, no meshes, no inertias.
  Joint origins, axes and limits are copied unchanged from baxter_description/urdf/baxter.urdf
  (RethinkRobotics/baxter_common, release 1.2.0), which carries this notice:

  Copyright (c) 2013-2015, Rethink Robotics
  All rights reserved.

  Redistribution and use in source and binary forms, with or without
  modification, are permitted provided that the following conditions are met:

  1. Redistributions of source code must retain the above copyright notice,
     this list of conditions and the following disclaimer.
  2. Redistributions in binary form must reproduce the above copyright
     notice, this list of conditions and the following disclaimer in the
     documentation and/or other materials provided with the distribution.
  3. Neither the name of the Rethink Robotics nor the names of its
     contributors may be used to endorse or promote products derived from
     this software without specific prior written permission.

  THIS SOFTWARE IS PROVIDED BY THE COPYRIGHT HOLDERS AND CONTRIBUTORS "AS IS"
  AND ANY EXPRESS OR IMPLIED WARRANTIES, INCLUDING, BUT NOT LIMITED TO, THE
  IMPLIED WARRANTIES OF MERCHANTABILITY AND FITNESS FOR A PARTICULAR PURPOSE
  ARE DISCLAIMED. IN NO EVENT SHALL THE COPYRIGHT OWNER OR CONTRIBUTORS BE
  LIABLE FOR ANY DIRECT, INDIRECT, INCIDENTAL, SPECIAL, EXEMPLARY, OR
  CONSEQUENTIAL DAMAGES (INCLUDING, BUT NOT LIMITED TO, PROCUREMENT OF
  SUBSTITUTE GOODS OR SERVICES; LOSS OF USE, DATA, OR PROFITS; OR BUSINESS
  INTERRUPTION) HOWEVER CAUSED AND ON ANY THEORY OF LIABILITY, WHETHER IN
  CONTRACT, STRICT LIABILITY, OR TORT (INCLUDING NEGLIGENCE OR OTHERWISE)
  ARISING IN ANY WAY OUT OF THE USE OF THIS SOFTWARE, EVEN IF ADVISED OF THE
  POSSIBILITY OF SUCH DAMAGE.

  Units: metres and radians (URDF convention); velocity limits in rad/s.
-->
<robot name="baxter">
  <link name="base"/>
  <link name="torso"/>
  <link name="left_arm_mount"/>
  <link name="left_upper_shoulder"/>
  <link name="left_lower_shoulder"/>
  <link name="left_upper_elbow"/>
  <link name="left_lower_elbow"/>
  <link name="left_upper_forearm"/>
  <link name="left_lower_forearm"/>
  <link name="left_wrist"/>
  <link name="left_hand"/>
  <link name="left_gripper_base"/>
  <link name="left_gripper"/>
  <link name="right_arm_mount"/>
  <link name="right_upper_shoulder"/>
  <link name="right_lower_shoulder"/>
  <link name="right_upper_elbow"/>
  <link name="right_lower_elbow"/>
  <link name="right_upper_forearm"/>
  <link name="right_lower_forearm"/>
  <link name="right_wrist"/>
  <link name="right_hand"/>
  <link name="right_gripper_base"/>
  <link name="right_gripper"/>
  <joint name="torso_t0" type="fixed">
    <parent link="base"/>
    <child link="torso"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="left_torso_arm_mount" type="fixed">
    <parent link="torso"/>
    <child link="left_arm_mount"/>
    <origin xyz="0.024645 0.219645 0.118588" rpy="0 0 0.7854"/>
  </joint>
  <joint name="left_s0" type="revolute">
    <parent link="left_arm_mount"/>
    <child link="left_upper_shoulder"/>
    <origin xyz="0.055695 0 0.011038" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.70167993878" upper="1.70167993878" effort="50.0" velocity="1.5"/>
  </joint>
  <joint name="left_s1" type="revolute">
    <parent link="left_upper_shoulder"/>
    <child link="left_lower_shoulder"/>
    <origin xyz="0.069 0 0.27035" rpy="-1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.147" upper="1.047" effort="100.0" velocity="1.5"/>
  </joint>
  <joint name="left_e0" type="revolute">
    <parent link="left_lower_shoulder"/>
    <child link="left_upper_elbow"/>
    <origin xyz="0.102 0 0" rpy="1.57079632679 0 1.57079632679"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.05417993878" upper="3.05417993878" effort="50.0" velocity="1.5"/>
  </joint>
  <joint name="left_e1" type="revolute">
    <parent link="left_upper_elbow"/>
    <child link="left_lower_elbow"/>
    <origin xyz="0.069 0 0.26242" rpy="-1.57079632679 -1.57079632679 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.05" upper="2.618" effort="50.0" velocity="1.5"/>
  </joint>
  <joint name="left_w0" type="revolute">
    <parent link="left_lower_elbow"/>
    <child link="left_upper_forearm"/>
    <origin xyz="0.10359 0 0" rpy="1.57079632679 0 1.57079632679"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.059" upper="3.059" effort="15.0" velocity="4.0"/>
  </joint>
  <joint name="left_w1" type="revolute">
    <parent link="left_upper_forearm"/>
    <child link="left_lower_forearm"/>
    <origin xyz="0.01 0 0.2707" rpy="-1.57079632679 -1.57079632679 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.57079632679" upper="2.094" effort="15.0" velocity="4.0"/>
  </joint>
  <joint name="left_w2" type="revolute">
    <parent link="left_lower_forearm"/>
    <child link="left_wrist"/>
    <origin xyz="0.115975 0 0" rpy="1.57079632679 0 1.57079632679"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.059" upper="3.059" effort="15.0" velocity="4.0"/>
  </joint>
  <joint name="left_hand" type="fixed">
    <parent link="left_wrist"/>
    <child link="left_hand"/>
    <origin xyz="0 0 0.11355" rpy="0 0 0"/>
  </joint>
  <joint name="left_gripper_base" type="fixed">
    <parent link="left_hand"/>
    <child link="left_gripper_base"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="left_endpoint" type="fixed">
    <parent link="left_gripper_base"/>
    <child link="left_gripper"/>
    <origin xyz="0.0 0 0.025" rpy="0 0 0"/>
  </joint>
  <joint name="right_torso_arm_mount" type="fixed">
    <parent link="torso"/>
    <child link="right_arm_mount"/>
    <origin xyz="0.024645 -0.219645 0.118588" rpy="0 0 -0.7854"/>
  </joint>
  <joint name="right_s0" type="revolute">
    <parent link="right_arm_mount"/>
    <child link="right_upper_shoulder"/>
    <origin xyz="0.055695 0 0.011038" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.70167993878" upper="1.70167993878" effort="50.0" velocity="1.5"/>
  </joint>
  <joint name="right_s1" type="revolute">
    <parent link="right_upper_shoulder"/>
    <child link="right_lower_shoulder"/>
    <origin xyz="0.069 0 0.27035" rpy="-1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.147" upper="1.047" effort="100.0" velocity="1.5"/>
  </joint>
  <joint name="right_e0" type="revolute">
    <parent link="right_lower_shoulder"/>
    <child link="right_upper_elbow"/>
    <origin xyz="0.102 0 0" rpy="1.57079632679 0 1.57079632679"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.05417993878" upper="3.05417993878" effort="50.0" velocity="1.5"/>
  </joint>
  <joint name="right_e1" type="revolute">
    <parent link="right_upper_elbow"/>
    <child link="right_lower_elbow"/>
    <origin xyz="0.069 0 0.26242" rpy="-1.57079632679 -1.57079632679 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.05" upper="2.618" effort="50.0" velocity="1.5"/>
  </joint>
  <joint name="right_w0" type="revolute">
    <parent link="right_lower_elbow"/>
    <child link="right_upper_forearm"/>
    <origin xyz="0.10359 0 0" rpy="1.57079632679 0 1.57079632679"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.059" upper="3.059" effort="15.0" velocity="4.0"/>
  </joint>
  <joint name="right_w1" type="revolute">
    <parent link="right_upper_forearm"/>
    <child link="right_lower_forearm"/>
    <origin xyz="0.01 0 0.2707" rpy="-1.57079632679 -1.57079632679 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.57079632679" upper="2.094" effort="15.0" velocity="4.0"/>
  </joint>
  <joint name="right_w2" type="revolute">
    <parent link="right_lower_forearm"/>
    <child link="right_wrist"/>
    <origin xyz="0.115975 0 0" rpy="1.57079632679 0 1.57079632679"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.059" upper="3.059" effort="15.0" velocity="4.0"/>
  </joint>
  <joint name="right_hand" type="fixed">
    <parent link="right_wrist"/>
    <child link="right_hand"/>
    <origin xyz="0 0 0.11355" rpy="0 0 0"/>
  </joint>
  <joint name="right_gripper_base" type="fixed">
    <parent link="right_hand"/>
    <child link="right_gripper_base"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="right_endpoint" type="fixed">
    <parent link="right_gripper_base"/>
    <child link="right_gripper"/>
    <origin xyz="0.0 0 0.025" rpy="0 0 0"/>
  </joint>
</robot>
