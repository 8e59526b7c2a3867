"""Controller plugins shipped with rail_abs_controller."""
