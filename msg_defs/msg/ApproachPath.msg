# An approach path planned by the homotopy method of Seiya Ueno, "Numerical Methods for Trajectory
# Optimization of Aircraft": the curve of fixed length that minimises the curvature-rate cost
# J = integral of (d kappa / ds)^2 / 2 ds, within the bank and roll-rate limits, ending on a
# stabilised final (straight, wings level, along the runway) at the threshold.
# Revision 2 (constrained planning, energy and wind): adds linear_solve_bound, shortest_downrange,
# path_margin, height_margin, final_length, wind, source and the arrays height, air_x, air_y;
# nothing was renamed or removed (docs/interfaces.md: what a subscriber changes).
# Every sample array below has the same length N; sample i is at arc length arc_length[i].
# On the approach_path topic, status, message, residual_norm, linear_solves,
# linear_solve_bound, shortest_downrange, path_margin, solve_time and header.stamp describe
# the latest planning attempt, while downrange, cost, turn_direction, source and the arrays
# are the plan in force (the one bank_command follows),
# which a failed attempt leaves unchanged; N = 0 and downrange = cost = NaN when no plan
# is in force. The plan_approach service returns its own attempt's path, also when it
# failed (NOT_CONVERGED: the last iterate; N = 0 when nothing was solved).
# Frames: positions and headings are in the ENU frame named by header.frame_id;
# headings follow REP-103 (yaw counter-clockwise from east).

# Status constants (nondimensional codes).
uint8 STATUS_OK=0              # converged; the arrays hold the plan
uint8 STATUS_NOT_CONVERGED=1   # solver stopped before its tolerance (see the header above for the arrays)
uint8 STATUS_INFEASIBLE=2      # no path of the requested length / turn, or not the energy for one:
                               # with arrays, the best-effort path (the shortest flyable one) in force
uint8 STATUS_INVALID_INPUT=3   # the input state or request was malformed (NaN, airspeed <= 0, ...)
uint8 STATUS_STALE=4           # the aircraft state was older than the allowed age
uint8 STATUS_NO_PLAN=5         # no plan has been made yet

# Source constants for source (nondimensional).
uint8 SOURCE_HOMOTOPY=0        # the optimum found by the homotopy method (within the limits, verified)
uint8 SOURCE_GEOMETRIC=1       # the flyable fallback path (clothoid turns and straights, verified)

# Turn direction constants for turn_direction (nondimensional).
int8 TURN_RIGHT=-1             # clockwise seen from above (negative curvature)
int8 TURN_STRAIGHT=0           # no net turn
int8 TURN_LEFT=1               # counter-clockwise seen from above (positive curvature)

# header.stamp: stamp of the aircraft state the attempt planned from (s, ROS time).
# header.frame_id: the ENU frame of x, y and heading below.
std_msgs/Header header

# Outcome of the planning: one of the STATUS_* constants above (nondimensional).
uint8 status

# Human-readable detail on status (free text, no unit).
string message

# Total path length of the plan, start to end (m).
float64 downrange

# Optimal cost J = integral of (d kappa / ds)^2 / 2 ds over the path (1/m^3, dimensional).
float64 cost

# Norm of the final residual of the solver's nonlinear equations (nondimensional).
float64 residual_norm

# Number of linear systems solved by the homotopy continuation (count, no unit).
uint32 linear_solves

# Most linear systems the attempt could have solved, known before solving (count, no unit):
# every turn branch, retry and fallback of the planner; a solve on k times the nodes counts k.
uint32 linear_solve_bound

# Shortest flyable path D from the attempt's state (m): the Dubins length with the turn radius
# of the bank limit at the plan's airspeed; no flyable path is shorter. NaN for an invalid state.
float64 shortest_downrange

# Path margin of the attempt: its downrange minus shortest_downrange (m of path; < 0: INFEASIBLE).
float64 path_margin

# Height margin of the attempt (m of height; + = surplus): its planned height over the threshold
# above the arrival height (the glide reserve for a plan that spends the energy; < 0: short by that
# much). NaN when not planned.
float64 height_margin

# Length of the stabilised final at the end of the plan in force (m; 0 without one).
float64 final_length

# Air-mass velocity the plan in force was made for (m/s, ENU in header.frame_id, the direction
# the air moves toward; zero in still air).
geometry_msgs/Vector3 wind

# Wall-clock time spent planning (s).
float64 solve_time

# Turn direction of the plan: one of the TURN_* constants above (nondimensional).
int8 turn_direction

# Where the plan in force comes from: one of the SOURCE_* constants above (nondimensional).
uint8 source

# Arc length of each sample from the start of the plan (m, increasing, first = 0).
float64[] arc_length

# East coordinate of each sample (m, ENU in header.frame_id).
float64[] x

# North coordinate of each sample (m, ENU in header.frame_id).
float64[] y

# Track heading at each sample (rad, ENU yaw counter-clockwise from east).
float64[] heading

# Path curvature at each sample (1/m, positive = left turn / counter-clockwise).
float64[] curvature

# Curvature rate d curvature / d arc length at each sample (1/m^2).
float64[] curvature_rate

# Bank angle for a coordinated turn at each sample (rad, REP-103 roll: right wing down
# positive, so a left turn has negative bank): tan(bank) = -curvature * V^2 / g, V the
# speed the plan was made for (the airspeed parameter if > 0, else the state's airspeed).
float64[] bank_angle

# Planned height at each sample (m, the z of header.frame_id, same datum as the state's position),
# from the glide model (docs/planning.md).
float64[] height

# Position of each sample relative to the air mass (m, ENU in header.frame_id): the ground
# position minus the air mass's displacement since the plan's state, wind * t. Equal to x, y in
# still air; bank follows from this air path's curvature.
float64[] air_x
float64[] air_y
