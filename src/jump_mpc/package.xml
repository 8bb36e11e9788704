<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>jump_mpc</name>
  <version>0.1.0</version>
  <description>Single-rigid-body MPC of the jump (OSQP) and the 30 Hz MPC node publishing force-compensation torques.</description>
  <maintainer email="dev@a1-jump.invalid">a1-jump developers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>a1_robot</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- pip-only, no rosdep key: osqp (README, *Building with colcon*) -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>jump_planner</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
