<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>taem_guidance</name>
  <version>0.1.0</version>
  <description>
    Guidance for the X-34 TAEM (terminal area energy management) glide:
    trajectory optimisation, fallback alpha laws, a point-mass simulator and
    an MCAP flight recorder, as ROS 2 nodes.
  </description>
  <!-- catkin_pkg rejects toy addresses such as a@b.c: keep a realistic one. -->
  <maintainer email="taem-guidance@example.com">TAEM guidance team</maintainer>
  <license>Apache-2.0</license>

  <depend>taem_msgs</depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <!-- mcap, mcap-ros2-support and rosbags have no rosdep keys: they come from
       requirements/py.txt, as does everything else on the PyPI-only machines. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
