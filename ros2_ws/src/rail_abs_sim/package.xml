<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rail_abs_sim</name>
  <version>0.1.0</version>
  <description>Wheelset braking plant in a curve (Turabimana et al. 2020), driver, bag recorder and player, scenario runner and bag analysis for the rail-abs test bench.</description>
  <maintainer email="dev@rail-abs.example.org">rail-abs developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>  <!-- launch/graph.launch.py -->
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>rail_abs_msgs</exec_depend>
  <exec_depend>rail_abs_controller</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>  <!-- the plant kernel, the package model/kernel/ -->
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-ruamel.yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- For the mcap module: rosdep has no key of mcap's own; this pip key installs
       mcap-ros2-support, which requires mcap, which requires lz4 and zstandard (imported too,
       no rosdep key of their own either). tests/setup/test_package_deps.py has the table. -->
  <exec_depend>mcap-ros2-support</exec_depend>
  <!-- sweeps: pandas and tqdm; Dask (dask, distributed) and pyarrow have no rosdep key and come
       from the repository's requirements.lock -->
  <exec_depend>python3-pandas</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-setuptools</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
