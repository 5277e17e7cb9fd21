# expect: setpoint: expected a mapping with f_c_d, found nothing (the section is required)
environment:
  k_c: 10.0
  b_c: 0.3
