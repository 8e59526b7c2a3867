# The paper's run (Turabimana et al. 2020, Figure 6): braking from 80 km/h in a 300 m curve with
# the bang-bang ABS on the resultant creepage. The wheelset alone is simulated (Table 1: axle load
# 12262.5 N = 1250 kg x g). Adhesion, brake pressure and cant are not in the paper: the choices
# here are documented in docs/model.md (sections 4, 7 and 11, V7). Flange contact is off: the
# paper models none, and the paper preset keeps flange_contact false (docs/model.md section 5.3).
name: paper
description: Bang-bang ABS, 80 km/h to rest in the paper's 300 m right-hand curve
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
  name: bang_bang
  params: {threshold: 0.18, hysteresis: 0.02, cutout_speed: 1.0}
control:
  dt: 0.001           # 1 kHz in the library; the ROS graph runs it at 100 Hz (dt: 0.01)
  max_substep: 0.001
end:
  t_max: 60.0
