<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ft_formation</name>
  <version>0.1.0</version>
  <description>
    Distributed fault-tolerant formation control for multi-agent systems under
    semi-Markov switching topologies, actuator faults and lossy, delayed links (rclpy).
  </description>
  <maintainer email="ft-formation@users.noreply.github.com">ft_formation developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- filterpy has a pip-backed rosdep key. -->
  <exec_depend>python3-filterpy-pip</exec_depend>
  <!--
    cvxpy, clarabel, scs, rosbags and mcap have no rosdep key (python3-cvxpy-pip is
    end-of-life in rosdistro): they are installed by scripts/setup.sh from
    scripts/requirements.txt into the project's venv. So is osqp, the QP solver of the
    run-time allocator fault_weighted_qp (a direct dependency, not only cvxpy's). So is
    distributed (Dask), which runs Monte Carlo batches and design sweeps on a cluster.
  -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-xdist</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
