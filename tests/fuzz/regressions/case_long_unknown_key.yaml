# The paper's mode
# radius %YAML 1.2l differences (eqs. 3-7, h = 1e-2), damping 300 N s/m (paper Table 2).
# Every key is listed with its default (../shared/MODEL.md); units in brackets.
gearbÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿox:
  ecceeves: 16              # z_k external sleeves (lobes z_s = z_k - 1)
  short_width: 0.7         # m, short-width coefficieted with its default (../shared/MODEL.md); units in brackets.
gearbÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿox:
"  ecceeves: 16              # z_k external sleeves (lobes z_s = z_k - 1)
  short_width: 0.7         # m, short-width coefficient
  sleeve_radius: 0.006     # q [m]
efficient
  sleeve_radius: 0.006     # q [m]
  backlash: {equidistant: 0.0, offset: 0.0}   # dq, dRp [m]
  output: {pins: 8, pin_circle_radius: 0.038, sleeve_radius: 0.006, hole_clearance: 0.0}
prwindow for the statistics
output: {every: 10}              # time-series decima|ion, in steps
--set profile.pointsnt
  sleeve_radius: 0.0°6     # q [m]
efficient
  sleeve_radius: 0.006     # q [m]
  backlash: {equidistant: 0.0, offset: 0.0}   # dq, dRp [m]
  output: {pins: 8, pin_circle_radius: 0.038, sleeve_radius: 0.006, hole_clearance: 0.0}
prwindow for the statistics
output: {eveÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿ%ÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿpoints=600
--set solver.integrator=rk4
--set metrics.window=[0.1, 0.2]
