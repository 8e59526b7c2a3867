"""ROS 2 nodes of rail_abs_sim: thin adapters over the model library."""
