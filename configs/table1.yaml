# Table I of Carloni, Sanfelice, Teel, Melchiorri (Section VII):
# "Controller design parameters for variable k_c, fixed b_c".
# hforce sweep configs/table1.yaml regenerates it. Rows of Table I take k_f
# from the paper's column (40 for k_c = 10: the printed 16 is a misprint).
sweep:
  k_c: [1, 5, 10, 20, 50, 100, 200, 500]   # N/mm, the paper's rows
  b_c: 0.3              # N s/mm
  f_c_d: 5.0            # N
  k_p: 2.0              # position gain, Section VII
  k_d: 0.5              # position damping gain, Section VII
  force_bandwidth: 20.0 # rad/s: k_f = omega^2/k_c for rows the paper does not have
  search_range: 100.0   # mm, farthest start tried for the frontier columns
  contact: kelvin-voigt # the paper's eq. (5)
  bounce: x1            # a bounce: back to x1 < 0 after first contact
