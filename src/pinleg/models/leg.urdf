<?xml version="1.0" encoding="utf-8"?>
<robot xmlns:pinleg="urn:pinleg:urdf" name="pinleg_right_leg">
  <link name="pelvis">
    <visual name="pelvis_visual">
      <geometry>
        <box size="0.1 0.12 0.267125" />
      </geometry>
      <origin xyz="-0.05 0.0 0.0835625" rpy="0.0 0.0 0.0" />
      <material name="joint">
        <color rgba="0.3 0.3 0.35 1.0" />
      </material>
    </visual>
  </link>
  <link name="thigh">
    <inertial>
      <origin xyz="0.18564874999999997 0.0 0.0" rpy="0.0 0.0 0.0" />
      <mass value="7.5" />
      <inertia ixx="0.05789341846093749" ixy="0.0" ixz="0.0" iyy="0.14383831079296877" iyz="0.0" izz="0.14383831079296877" />
    </inertial>
    <visual name="thigh_visual">
      <geometry>
        <cylinder radius="0.05982558139534883" length="0.42874999999999996" />
      </geometry>
      <origin xyz="0.21437499999999998 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0" />
      <material name="skin">
        <color rgba="0.87 0.72 0.6 1.0" />
      </material>
    </visual>
    <visual name="thigh_joint">
      <geometry>
        <sphere radius="0.07179069767441859" />
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <material name="joint">
        <color rgba="0.3 0.3 0.35 1.0" />
      </material>
    </visual>
  </link>
  <link name="shank">
    <inertial>
      <origin xyz="0.1864065 0.0 0.0" rpy="0.0 0.0 0.0" />
      <mass value="3.4875" />
      <inertia ixx="0.010174241531474986" ixy="0.0" ixz="0.0" iyy="0.05894872467198749" iyz="0.0" izz="0.05894872467198749" />
    </inertial>
    <visual name="shank_visual">
      <geometry>
        <cylinder radius="0.04786046511627907" length="0.4305" />
      </geometry>
      <origin xyz="0.21525 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0" />
      <material name="skin">
        <color rgba="0.87 0.72 0.6 1.0" />
      </material>
    </visual>
    <visual name="shank_joint">
      <geometry>
        <sphere radius="0.05743255813953488" />
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <material name="joint">
        <color rgba="0.3 0.3 0.35 1.0" />
      </material>
    </visual>
  </link>
  <link name="foot">
    <inertial>
      <origin xyz="0.133 0.0 0.0" rpy="0.0 0.0 0.0" />
      <mass value="1.0875000000000001" />
      <inertia ixx="0.021897876437500005" ixy="0.0" ixz="0.0" iyy="0.017361200718749997" iyz="0.0" izz="0.017361200718749997" />
    </inertial>
    <visual name="foot_visual">
      <geometry>
        <box size="0.31920000000000004 0.025126744186046508 0.08375581395348836" />
      </geometry>
      <origin xyz="0.10640000000000001 0.0 0.0" rpy="0.0 0.0 0.0" />
      <material name="skin">
        <color rgba="0.87 0.72 0.6 1.0" />
      </material>
    </visual>
    <visual name="foot_joint">
      <geometry>
        <sphere radius="0.050253488372093015" />
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <material name="joint">
        <color rgba="0.3 0.3 0.35 1.0" />
      </material>
    </visual>
  </link>
  <link name="toe">
    <visual name="toe_visual">
      <geometry>
        <sphere radius="0.012" />
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <material name="joint">
        <color rgba="0.3 0.3 0.35 1.0" />
      </material>
    </visual>
  </link>
  <link name="heel">
    <visual name="heel_visual">
      <geometry>
        <sphere radius="0.012" />
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <material name="joint">
        <color rgba="0.3 0.3 0.35 1.0" />
      </material>
    </visual>
  </link>
  <joint name="hip" type="revolute">
    <parent link="pelvis" />
    <child link="thigh" />
    <origin xyz="0.0 0.0 0.167125" rpy="0.0 0.0 0.0" />
    <axis xyz="0.0 0.0 1.0" />
    <limit effort="250.0" velocity="10.0" lower="-0.3490658503988659" upper="2.0943951023931953" />
    <pinleg:comfort lower="0.2748893571891069" upper="0.6902777191637572" />
  </joint>
  <joint name="knee" type="revolute">
    <parent link="thigh" />
    <child link="shank" />
    <origin xyz="0.42874999999999996 0.0 0.0" rpy="0.0 0.0 0.0" />
    <axis xyz="0.0 0.0 -1.0" />
    <limit effort="250.0" velocity="10.0" lower="0.0" upper="2.059488517353309" />
    <pinleg:comfort lower="0.0" upper="0.6902777191637572" />
  </joint>
  <joint name="ankle" type="revolute">
    <parent link="shank" />
    <child link="foot" />
    <origin xyz="0.4305 0.0 0.0" rpy="0.0 0.0 0.0" />
    <axis xyz="0.0 0.0 1.0" />
    <limit effort="150.0" velocity="10.0" lower="0.8726646259971648" upper="2.199114857512855" />
    <pinleg:comfort lower="1.3569934934255912" upper="1.8029251173101424" />
  </joint>
  <joint name="toe_joint" type="fixed">
    <parent link="foot" />
    <child link="toe" />
    <origin xyz="0.266 0.0 0.0" rpy="0.0 0.0 0.0" />
  </joint>
  <joint name="heel_joint" type="fixed">
    <parent link="foot" />
    <child link="heel" />
    <origin xyz="-0.0532 0.0 0.0" rpy="0.0 0.0 0.0" />
  </joint>
  <material name="skin">
    <color rgba="0.87 0.72 0.6 1.0" />
  </material>
  <material name="joint">
    <color rgba="0.3 0.3 0.35 1.0" />
  </material>
</robot>
