<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>homotopy_guidance</name>
  <version>0.1.0</version>
  <description>
    ROS 2 node for onboard emergency-approach guidance: plans the minimum
    curvature-rate path with homotopy_core and publishes bank commands.
  </description>
  <maintainer email="guidance-team@example.com">Homotopy guidance team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>homotopy_guidance_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- Not rosdep keys, installed from the lock by ros2_ws/bootstrap.sh: homotopy_core (this
       repository) and rosbags (bag replay and recording, no rosbag2 wheels exist). -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
