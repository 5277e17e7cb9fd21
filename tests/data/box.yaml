environment: {k_c: [5.0, 50.0], b_c: 0.3}
setpoint: {f_c_d: 5.0}
