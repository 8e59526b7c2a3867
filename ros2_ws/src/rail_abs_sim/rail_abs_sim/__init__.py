"""rail_abs_sim: the plant, driver, recorder, player and scenario runner of rail-abs."""
