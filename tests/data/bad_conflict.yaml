# expect: 10: controller.force_bandwidth: expected only one of controller.k_f, controller.force_bandwidth, found controller.k_f (line 9) and controller.force_bandwidth (line 10) (both set the force gain k_f)
# expect: 13: controller.margin: expected only one of controller.rho, controller.margin, controller.P_f, found controller.rho (line 11), controller.P_f (line 12) and controller.margin (line 13) (each one chooses P_f)
environment:
  k_c: 10.0
  b_c: 0.3
setpoint:
  f_c_d: 5.0
controller:
  k_f: 40.0
  force_bandwidth: 20.0
  rho: 0.3
  P_f: [[1.0, 0.06], [0.06, 0.3]]
  margin: 0.1
