"""rail_abs_controller: wheel slide protection controllers and their plugin host."""
