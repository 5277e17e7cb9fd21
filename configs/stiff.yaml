# Stiff material: Table I of Carloni et al., row k_c = 100 N/mm
# (printed there: x1_d = 0.0182 mm, x2* = 0.0596 mm/s, k_f = 4).
# Units: mm, s, N (unit mass).

environment:
  k_c: 100.0    # N/mm, contact stiffness, Table I
  b_c: 0.3      # N s/mm, contact damping (fixed in Table I)

setpoint:
  f_c_d: 5.0    # N, desired contact force (fixed in Table I)

controller:
  k_f: 4.0      # force-loop gain, Table I (k_f k_c = 400, i.e. 20 rad/s)
