# The same 2 kg arm pressing on steel (behind the tool and the force sensor):
# docs/robot.md. Units: mm, s, N; mass in N s^2/mm (1 kg = 0.001).
# On a stiff surface k_f = m w^2/k_c is small: the certified impact speed x2*
# is tiny and a sensor bias is amplified by (1 - k_f)/k_f (docs/robot.md).

environment:
  k_c: 2000.0   # N/mm (2e6 N/m): steel seen through the tool and the sensor; x1_F = 5 um
  b_c: 2.0      # N s/mm: b_c/(2 sqrt(k_c m)) = 0.5 with the 2 kg arm

setpoint:
  f_c_d: 10.0   # N, desired contact force
  f_c_max: 20.0 # N

controller:
  k_p: 1.8      # N/mm: m w_p^2 with w_p = 30 rad/s (the foam arm's position loop)
  k_d: 0.12     # N s/mm: 2 sqrt(k_p m), critically damped
  force_bandwidth: 200.0  # rad/s: k_f = m w^2/k_c = 0.04; force loop zeta = w b_c/(2 k_c) = 0.1
  rate: 500.0   # Hz
  delay_samples: 1  # 2 ms

plant:
  mass: 0.002   # N s^2/mm = 2 kg

sensor:
  filter: lowpass
  cutoff: 30.0  # Hz: a = 0.314 at 500 Hz

actuator:
  u_max: 50.0   # N
