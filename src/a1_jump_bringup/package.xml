<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>a1_jump_bringup</name>
  <version>0.1.0</version>
  <description>Node graphs, their launch files, the venv process runner, the headless lockstep harness, MCAP recording, plots and replay, and the a1-jump command.</description>
  <maintainer email="dev@a1-jump.invalid">a1-jump developers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>a1_robot</exec_depend>
  <exec_depend>jump_planner</exec_depend>
  <exec_depend>jump_mpc</exec_depend>
  <exec_depend>joint_pd_bridge</exec_depend>
  <exec_depend>a1_sim_bridge</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>python3-mujoco-pip</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>mcap-ros2-support</exec_depend>
  <!-- pip-only, no rosdep key: imageio-ffmpeg (the MP4 writer) (README, *Building with colcon*) -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
