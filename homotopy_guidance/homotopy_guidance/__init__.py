"""ROS 2 guidance node: plans emergency approaches with homotopy_core and commands bank."""
