# A 2 kg arm pressing on foam: the worked example of docs/robot.md.
# Units: mm, s, N; mass in N s^2/mm (1 kg = 0.001).
# The design (Section V) is made for the Kelvin-Voigt numbers and the mass;
# verify runs its certified starts on the sampled loop described below.

environment:
  k_c: 2.0      # N/mm (2000 N/m): soft foam; x1_F = f_c_d/k_c = 5 mm
  b_c: 0.05     # N s/mm (50 N s/m): b_c/(2 sqrt(k_c m)) = 0.4 with the 2 kg arm

setpoint:
  f_c_d: 10.0   # N, desired contact force
  f_c_max: 20.0 # N, the most the foam (or the part) may see

controller:
  k_p: 1.8      # N/mm: m w_p^2 with w_p = 30 rad/s
  k_d: 0.12     # N s/mm: 2 sqrt(k_p m), critically damped position loop
  force_bandwidth: 40.0  # rad/s: k_f = m w^2/k_c = 1.6; force loop zeta = w b_c/(2 k_c) = 0.5
  rate: 500.0   # Hz, the controller's sample rate
  delay_samples: 1  # one sample (2 ms) from a sample to applying its u

plant:
  mass: 0.002   # N s^2/mm = 2 kg, effective mass along the contact normal

sensor:
  filter: lowpass
  cutoff: 30.0  # Hz: a = 1 - exp(-2 pi 30/500) = 0.314

actuator:
  u_max: 50.0   # N, actuator limit along the normal
