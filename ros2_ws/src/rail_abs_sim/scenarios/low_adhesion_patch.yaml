# A low-adhesion patch (leaves, mu0 0.08) on dry straight track: the case that tests a wheel
# slide protection. The paper's wheelset brakes from 80 km/h with full service demand at t = 0;
# the patch lies between 60 m and 120 m.
name: low_adhesion_patch
description: Paper wheelset, 80 km/h, dry straight track with a low-adhesion patch at 60-120 m
vehicle:
  preset: paper
track:
  segments:
    - {kind: straight, length: 1000.0}
adhesion:
  condition: dry
  along_track: [{from: 60.0, to: 120.0, condition: low}]
initial:
  speed: 22.2222      # 80 km/h
driver:
  p_full_service: 3.0e+5
  p_emergency: 4.0e+5
  steps:
    - {time: 0.0, demand: 1.0, emergency: false}
controller:
  name: bang_bang
  params: {threshold: 0.18, hysteresis: 0.02, cutout_speed: 1.0}
control:
  dt: 0.001
  max_substep: 0.001
end:
  t_max: 60.0
