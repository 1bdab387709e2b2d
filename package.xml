<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>snake_ros</name>
  <version>0.1.0</version>
  <description>
    Simulation and control of a planar snake robot after Liljeback, Pettersen, Stavdahl and
    Gravdahl, "Fundamental properties of snake robot locomotion" (IROS 2010): the complex
    model with viscous or Coulomb friction, lateral undulation, the paper's control laws,
    and a live check of its Proposition 1, with MCAP recording and replay.
  </description>
  <maintainer email="dev@snake-ros.invalid">snake_ros developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- not in rosdep on every distro: installed with pip (requirements.txt) -->
  <!-- numba, mcap, imageio, foxglove-sdk (the live view of snake-ros bringup) -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <!-- the lint tests (test/lint/test_flake8.py, test/lint/test_pep257.py): flake8 with its
       plugins and pydocstyle, as ament_flake8 and ament_pep257 bring them -->
  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <!-- also installed with pip (requirements-test.txt): mujoco, rosbags -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
