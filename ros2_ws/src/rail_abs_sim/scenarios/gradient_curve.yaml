# Braking on a gradient curve (the paper's second case): a light-rail bogie (preset lrv, two axles,
# about 10 t per axle, longitudinal load transfer between the axles) enters a 300 m left-hand curve
# through a clothoid on a 2.5 % down gradient and makes an emergency stop on a wet rail that turns
# to low adhesion for 3 s of the stop. Values are illustrative assumptions.
name: gradient_curve
description: LRV bogie, emergency stop from 60 km/h in a 300 m left curve on a 2.5 % down gradient
vehicle:
  preset: lrv
track:
  segments:
    - {kind: straight, length: 20.0, gradient_permille: -25.0}
    - {kind: clothoid, length: 40.0, radius: 300.0, direction: left, cant_mm: 80.0, gradient_permille: -25.0}
    - {kind: curve, length: 600.0, radius: 300.0, direction: left, cant_mm: 80.0, gradient_permille: -25.0}
adhesion:
  condition: wet
  in_time: [{from: 2.0, to: 5.0, condition: low}]
initial:
  speed: 16.6667      # 60 km/h
  lateral: centred
driver:
  p_full_service: 4.5e+5
  p_emergency: 6.0e+5
  steps:
    - {time: 0.5, demand: 1.0, emergency: true}
controller:
  name: bang_bang
  params: {threshold: 0.18, hysteresis: 0.02, cutout_speed: 1.0}
control:
  dt: 0.001
  max_substep: 0.001
end:
  t_max: 60.0
