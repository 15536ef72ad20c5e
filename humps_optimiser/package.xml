<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>humps_optimiser</name>
  <version>0.1.0</version>
  <description>Hump-design evaluation (EvaluateDesign service) and optimisation (OptimiseHump action: genetic algorithm and others over the hump length) on the humps simulation pipeline.</description>
  <maintainer email="humps@example.org">humps dev</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>humps_msgs</exec_depend>
  <exec_depend>humps_sim</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <!-- Python libraries, by their rosdep keys (a "-pip" key where rosdistro has none) -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pymoo-pip</exec_depend>
  <exec_depend>python3-dask</exec_depend>
  <exec_depend>python3-distributed</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
