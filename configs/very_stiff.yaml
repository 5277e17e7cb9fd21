# Very stiff material: Table I of Carloni et al., row k_c = 500 N/mm
# (printed there: x1_d = 0.0007 mm, x2* = 0.0024 mm/s, k_f = 0.8).
# Units: mm, s, N (unit mass). The admissible rho interval of this row is very
# narrow, about [0.002497, 0.002503]: leave rho to the design.

environment:
  k_c: 500.0    # N/mm, contact stiffness, Table I
  b_c: 0.3      # N s/mm, contact damping (fixed in Table I)

setpoint:
  f_c_d: 5.0    # N, desired contact force (fixed in Table I)

controller:
  k_f: 0.8      # force-loop gain, Table I (k_f k_c = 400, i.e. 20 rad/s)
