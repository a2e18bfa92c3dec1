# The manipulator-tripod of the seed paper (section 8), in SI units: m, kg, N, s, rad.
# Frames and symbols: docs/model.md.
name: paper

geometry:
  OB: 0.3553   # hinges B, C of links 2, 3 at (+-OB, 0, 0); identified from the initial reading
  OA: 0.7911   # hinge A of link 1 on the tilting base; identified from the initial reading
  OK: 0.5554   # not in the paper: with DK, puts l4 = 0.903 m at phi = 0.323 rad
  DK: 0.100    # not in the paper: chosen

links:          # "initial length" + stroke
  l1: {min: 1.160, max: 1.770}
  l2: {min: 1.140, max: 1.750}
  l3: {min: 1.140, max: 1.750}
  l4: {min: 0.843, max: 1.300}

actuator:       # SKF CAHB-21 class
  force_max: 2300          # N, pushing and pulling
  speed_unloaded: 0.065    # m/s
  speed_full_load: 0.045   # m/s at force_max

masses:         # kg
  m: 50        # at the gripper M
  m_A: 60      # at hinge A of the tilting base
  m_G: 15      # payload

gravity: 9.81
singularity_threshold: 1.0e-6

# Not in the paper: assumed limits, each a cone of half_angle (rad) about axis, which the link's
# direction (pointing away from the hinge) must stay within. Axes of A, B, C, A4 are in base
# coordinates (x along the tilt axis, u forward, v along OA); D's is in the tripod frame.
# enabled: false switches them all off (as does the command-line flag --no-hinge-limits).
hinge_limits:
  enabled: true
  A:  {axis: [0, 1, 0], half_angle: 1.0471975512}                  # 60 deg about forward
  B:  {axis: [0, 1, 0], half_angle: 1.0471975512}
  C:  {axis: [0, 1, 0], half_angle: 1.0471975512}
  D:  {axis: [0, 0.6087614290, 0.7933533403], half_angle: 0.6108652382}  # 35 deg about 37.5 deg forward of vertical
  A4: {axis: [0, 0, -1], half_angle: 1.0471975512}                 # 60 deg about -v

# Not in the paper: the DCU's settings (docs/model.md; every other one has its default). This simulated
# machine's turntable starts at its EPOS's zero, so it is not required to home first; a real machine's
# file leaves `required` out (true): its turntable refuses moves until `tripod home --turntable`.
dcu:
  homing: {required: false}
