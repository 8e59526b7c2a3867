# The paper run with no wheel slide protection: the valve follows the driver demand.
# Otherwise identical to paper.yaml (see its header and docs/model.md).
name: abs_off
description: The paper run with ABS off (the valve follows the demand)
vehicle:
  preset: paper
track:
  segments:
    # right-hand curve, kappa = -1/300 1/m; cant 100 mm over 1.435 m (assumption)
    - {kind: curve, length: 2000.0, radius: 300.0, direction: right, cant_mm: 100.0}
adhesion:
  condition: paper
initial:
  speed: 22.2222      # 80 km/h
  position: 0.0
  lateral: steady
driver:
  p_full_service: 3.0e5
  p_emergency: 4.0e5
  steps:
    - {time: 0.0, demand: 1.0, emergency: true}
controller:
  name: none
control:
  dt: 0.001           # 1 kHz in the library; the ROS graph runs it at 100 Hz (dt: 0.01)
  max_substep: 0.001
end:
  t_max: 60.0
