<?xml version="1.0"?>
<!-- A planar 2-link arm (lengths 0.3 m and 0.2 m, joints about z): its tool point (the
     frame origin of "tip") reaches the annulus 0.1 m <= r <= 0.5 m in the plane z = 0
     (tests/test_urdf_layers.py). -->
<robot name="planar2">
  <link name="base"/>
  <link name="upper">
    <collision>
      <origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder length="0.3" radius="0.02"/></geometry>
    </collision>
  </link>
  <link name="fore">
    <collision>
      <origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder length="0.2" radius="0.015"/></geometry>
    </collision>
  </link>
  <link name="tip"/>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1" velocity="1"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper"/><child link="fore"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1" velocity="1"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="fore"/><child link="tip"/>
    <origin xyz="0.2 0 0"/>
  </joint>
</robot>
