<?xml version="1.0"?>
<!--
  PHANToM Omni, reduced to the 3 actuated revolute joints used by Liu & Chopra
  (Sec. V: stylus removed, last two joints constrained): yaw base, shoulder,
  elbow. Serial-chain model for dynamics (no meshes, no collision).

  Pose at q = 0 (the paper's q(0)): upper arm horizontal along +x, forearm
  hanging straight down (-z). Joint 3 is relative to the upper arm, so the
  forearm's absolute pitch is q2 + q3, the form of the paper's formula (36).
  Positive q2 raises the upper arm; positive q3 swings the forearm forward.

  Parameter sources
  - Link lengths l1 = l2 = 0.135 m: published Omni kinematics (both arm
    segments 133-135 mm between joint axes).
  - Gravity amplitudes: the paper's identified values (Sec. V)
        1/2 m3 g l2        = 0.070 N·m  (forearm term, multiplies sin(q2+q3))
        1/2 (m2 + m3) g l1 = 0.085 N·m  (upper-arm term, multiplies cos(q2))
    With g = 9.81 m/s^2 (Pinocchio's default) this serial model reproduces (36)
    exactly (tests/robot_side/test_gravity.py checks it):
        m3 * g * c3              = 0.070   (c3: forearm centre of mass below elbow)
        (m2 * c2 + m3 * l1) * g  = 0.085   (c2: upper-arm centre of mass from shoulder)
    Chosen: c3 = 0.125 m (the gimbal sits at the forearm tip, so the forearm's
    centre of mass lies near it), c2 = l1/2 = 0.0675 m, hence
        m3 = 0.070 / (9.81 * 0.125)                 = 0.0570846 kg
        m2 = (0.085 - m3 * 9.81 * 0.135) / (9.81 * 0.0675) = 0.0141956 kg
  - Inertia structure after Cavusoglu, Feygin & Tendick (2002), PHANToM
    Premium 1.5 model: slender links with a small moment about the link axis
    and equal transverse moments, plus a turret body carrying the yaw axis.
    Values: thin-rod moments at the masses above (m L^2 / 12 transverse,
    1 % of that axial), turret Izz = 1.0e-3 kg·m^2 scaled from the Premium's
    base inertia by the Omni/Premium length ratio squared (0.135/0.215)^2
    and its lighter build.
  Damping is NOT in this file: set robot.damping (Bn, eq. (34)) in the scenario.

  Visual geometry (<visual> only: for the Rerun viewer; the dynamics read the
  <inertial> and <joint> elements alone, tests/test_bit_identity.py proves it)
  - upper arm and forearm: cylinders of length l1 = l2 = 0.135 m between the
    joint axes (the published kinematics above); radius 8 mm / 7 mm: the
    Omni's tubular links, estimated from product photos (illustrative).
  - turret: cylinder r 30 mm, 50 mm high about the yaw axis, and base: a
    plate with the Omni's footprint, 168 mm x 203 mm (SensAble PHANToM Omni
    specification sheet: 6 5/8 in W x 8 in D), placed 30 mm below the tip's
    reach at q = 0; their heights are illustrative.
  - tip: sphere r 10 mm, the stylus gimbal (illustrative).
-->
<robot name="phantom_omni">
  <material name="base_grey"><color rgba="0.35 0.37 0.40 1"/></material>
  <material name="arm_blue"><color rgba="0.20 0.55 0.95 1"/></material>
  <material name="tip_orange"><color rgba="1.0 0.55 0.1 1"/></material>

  <link name="base">
    <visual>
      <origin xyz="-0.03 0 -0.175" rpy="0 0 0"/>
      <geometry><box size="0.203 0.168 0.02"/></geometry>
      <material name="base_grey"/>
    </visual>
    <visual>
      <!-- pedestal from the plate up to the turret (illustrative) -->
      <origin xyz="0 0 -0.095" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.14"/></geometry>
      <material name="base_grey"/>
    </visual>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>
    </inertial>
  </link>

  <joint name="yaw" type="revolute">
    <parent link="base"/>
    <child link="turret"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7" upper="1.7" effort="0.35" velocity="20"/>
  </joint>

  <link name="turret">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.05"/></geometry>
      <material name="base_grey"/>
    </visual>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="1.0e-3" ixy="0" ixz="0" iyy="1.0e-3" iyz="0" izz="1.0e-3"/>
    </inertial>
  </link>

  <joint name="shoulder" type="revolute">
    <parent link="turret"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.5" upper="1.9" effort="0.35" velocity="20"/>
  </joint>

  <link name="upper_arm">
    <visual>
      <origin xyz="0.0675 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.008" length="0.135"/></geometry>
      <material name="arm_blue"/>
    </visual>
    <inertial>
      <origin xyz="0.0675 0 0" rpy="0 0 0"/>
      <mass value="0.0141956431456941"/>
      <inertia ixx="2.1559633e-07" ixy="0" ixz="0" iyy="2.1559633e-05" iyz="0" izz="2.1559633e-05"/>
    </inertial>
  </link>

  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.135 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.0" upper="1.9" effort="0.35" velocity="20"/>
  </joint>

  <link name="forearm">
    <visual>
      <origin xyz="0 0 -0.0675" rpy="0 0 0"/>
      <geometry><cylinder radius="0.007" length="0.135"/></geometry>
      <material name="arm_blue"/>
    </visual>
    <inertial>
      <origin xyz="0 0 -0.125" rpy="0 0 0"/>
      <mass value="0.05708460754332314"/>
      <inertia ixx="8.6697248e-05" ixy="0" ixz="0" iyy="8.6697248e-05" iyz="0" izz="8.6697248e-07"/>
    </inertial>
  </link>

  <link name="tip">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.01"/></geometry>
      <material name="tip_orange"/>
    </visual>
  </link>
  <joint name="tip_fixed" type="fixed">
    <parent link="forearm"/>
    <child link="tip"/>
    <origin xyz="0 0 -0.135" rpy="0 0 0"/>
  </joint>
</robot>
