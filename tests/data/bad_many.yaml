# expect: 12: environment.k_c: expected a number in [0.0001, 1e+07], found '10' (a string) (YAML reads this as text; write 10.0 for a number)
# expect: 13: environment.b_c: expected a number in [1e-06, 10000], found -0.3
# expect: 14: environment.k_C: expected a key of environment, found 'k_C' (did you mean 'k_c'?)
# expect: 17: setpoint.f_c_max: expected a number greater than setpoint.f_c_d = 9, found 8.0
# expect: 19: controller.k_p: expected a number in [1e-06, 1e+08], found true (a boolean)
# expect: 20: controller.k_d: expected a finite number, found .nan
# expect: 22: controller.x1_d_factor: expected only one of controller.x1_d, controller.x1_d_factor, found controller.x1_d (line 21) and controller.x1_d_factor (line 22) (both set x1_d)
# expect: 24: controller.P_f[0][1]: expected a number in [-1e+12, 1e+12], found 'x' (a string)
# expect: 26: controller.rho: expected only one of controller.rho, controller.margin, controller.P_f, found controller.P_f (line 23) and controller.rho (line 26) (each one chooses P_f)
# expect: 27: colour: expected a section name, found 'colour' (the sections are environment, setpoint, controller, plant, sensor, actuator, practical)
environment:
  k_c: "10"
  b_c: -0.3
  k_C: 10.0
setpoint:
  f_c_d: 9.0
  f_c_max: 8.0
controller:
  k_p: yes
  k_d: .nan
  x1_d: 1.0
  x1_d_factor: 2.0
  P_f:
    - [1.0, x]
    - [0.0, 1.0]
  rho: 0.5
colour: blue
