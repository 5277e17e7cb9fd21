# The shipped arm's example design (hybridforce/models/planar_arm.xml): its tool
# pressing on foam. Units: mm, s, N; mass in N s^2/mm (1 kg = 0.001).
# plant.mass_from reads the effective mass along the table normal,
# Lambda_n = 1/(n^T J M^-1 J^T n), from the model at the contact pose (the tool
# vertical on the table at x = 0.35 m): 1.297 kg = 0.001297 N s^2/mm.

environment:
  k_c: 2.0      # N/mm (2000 N/m): soft foam; x1_F = f_c_d/k_c = 2.5 mm
  b_c: 0.05     # N s/mm (50 N s/m): b_c/(2 sqrt(k_c m)) = 0.49 with Lambda_n = 1.3 kg

setpoint:
  f_c_d: 5.0    # N, desired contact force
  f_c_max: 15.0 # N, the most the foam may see

controller:
  k_p: 1.2      # N/mm: m w_p^2 with w_p = 30 rad/s
  k_d: 0.08     # N s/mm: about 2 sqrt(k_p m), a critically damped position loop
  force_bandwidth: 40.0  # rad/s: k_f = m w^2/k_c = 1.04
  rate: 1000.0  # Hz, the controller's sample rate
  delay_samples: 1  # one sample (1 ms) from a sample to applying its torques

plant:
  mass_from:
    model: planar_arm.xml   # relative to this file
    site: tool
    pose: [-0.3102321, 1.6208172, 0.2602113]  # rad: shoulder, elbow, wrist

sensor:
  filter: lowpass
  cutoff: 50.0  # Hz: a = 1 - exp(-2 pi 50/1000) = 0.27

actuator:
  u_max: 30.0   # N, along the normal (well within the joints' torque limits)
