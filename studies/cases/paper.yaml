# The paper's model: uniform arc-length discretization of the wheel profile, curvature
# radius by central differences (eqs. 3-7, h = 1e-2), damping 300 N s/m (paper Table 2).
# Every key is listed with its default (../shared/MODEL.md); units in brackets.
gearbox:
  eccentricity: 0.0028     # e [m]
  sleeves: 16              # z_k external sleeves (lobes z_s = z_k - 1)
  short_width: 0.7         # m, short-width coefficient
  sleeve_radius: 0.006     # q [m]
  backlash: {equidistant: 0.0, offset: 0.0}   # dq, dRp [m]
  output: {pins: 8, pin_circle_radius: 0.038, sleeve_radius: 0.006, hole_clearance: 0.0}
  errors:                  # manufacturing errors (MODEL.md §11); all 0: the nominal gearbox
    sleeve_radius: 0.0     # dr [m] per external sleeve: one value for all, or a list of 16
    sleeve_radial: 0.0     # dR [m] per sleeve: its centre moved outward
    sleeve_tangential: 0.0 # dT [m] per sleeve: its centre moved along its circle (+ ccw)
    eccentricity: 0.0      # de [m] of both cams (the wheels and holes are cut for e)
    phase: 0.0             # [rad] of wheel 2's cam, which sits at pi + phase
profile:
  discretization: arc_length   # parametric | arc_length | adaptive
  points: 4000                 # N
  bisection_tol: 1.0e-5        # eq. 15 [rad]
  curvature: fd                # circle3 | fd | analytic
  fd_step: 1.0e-2              # h, in the parameter t [rad]
  fd_precision: double         # double | single (eqs. 1, 4-7 in float, t +- h too, as Fortran REAL)
  circle3_precision: double    # double | single (eqs. 17-19 in float)
bodies:                        # paper Table 3: mass [kg], inertia [kg m^2]
  input_shaft:  {mass: 0.2341, inertia: 1.846e-6}
  output_shaft: {mass: 1.6345, inertia: 1.373e-4}
  wheel:        {mass: 0.5998, inertia: 1.575e-4}
  sleeve_ext:   {mass: 0.048,  inertia: 1.101e-5}
  sleeve_int:   {mass: 0.048,  inertia: 1.101e-5}
contact:
  law: impact          # impact | hunt_crossley | lankarani_nikravesh | flores | kelvin_voigt
  exponent: 1.5        # p
  damping: 300         # C [N s/m]
  damping_depth: 1.0e-4          # d_max [m]
  restitution: 0.8               # Lankarani-Nikravesh and Flores
  impact_velocity_min: 1.0e-3    # floor of the contact-start rate [m/s]
  hunt_crossley_alpha: 0.0       # [s/m]
  kelvin_voigt_stiffness: 1.0e8  # [N/m], kelvin_voigt only
  friction: {mu: 0.05, transition_velocity: 5.0e-5}   # [-], [m/s]
  points: deepest      # deepest | all
  search: window       # window | brute | exact (the continuous profile; points: deepest)
stiffness:
  model: hertz         # hertz | constant
  youngs_modulus: 2.06e11   # [Pa]
  poisson: 0.3
  constant: 31622777        # [N/m^1.5], constant model
  r_max: 1.0                # bound on |R| and R* [m]
  k_min: null               # null = no bound
  k_max: null
drive: {speed_rpm: 500, ramp_time: 0.2, ramp: cubic}   # ramp: cubic | linear; speed: rpm
load:  {torque: 22}                                    # [N m]
# speed_rpm and torque: a number or a profile of time (README, case files): {ramp: ...},
# {sine: ...}, {table: ...}, {steps: ...}; a speed profile starts at t = 0 (no ramp_time).
analysis: dynamic          # dynamic | static (the equilibrium under a constant load.torque)
static: {input_angle: 0.0} # phi_in [rad], held in the static analysis
solver:
  integrator: rk2      # rk2 (Heun) | rk2_midpoint | rk4 | dopri5 (adaptive)
  dt: 1.0e-5           # [s] fixed step; dopri5's first step
  rtol: 1.0e-6         # dopri5 only, with atol, dt_min, dt_max
  atol: 1.0e-9
  dt_min: 1.0e-8
  dt_max: 1.0e-4
  t_end: 0.5           # [s]
  baumgarte: {alpha: 0.0, beta: 0.0}
  state_precision: double   # double | single (y and t rounded to float after each step)
  drift_control: none       # none (the paper) | projection (q, v onto the joints after each step)
  perturbation: 0      # ensemble member k: wheel 1 starts k ulps off its conjugate angle
failure: {penetration: 1.0e-3, force: 1.0e6}   # [m], [N]
metrics: {window: [0.25, 0.5]}   # [s] steady-state window for the statistics
output: {every: 10}              # time-series decimation, in steps
