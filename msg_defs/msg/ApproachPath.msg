# An approach path planned by the homotopy method: the curve of fixed length that
# minimises the curvature-rate cost J = integral of (d kappa / ds)^2 / 2 ds.
# Every sample array below has the same length N; sample i is at arc length arc_length[i].
# On the approach_path topic, status, message, residual_norm, linear_solves, solve_time
# and header.stamp describe the latest planning attempt, while downrange, cost,
# turn_direction and the arrays are the plan in force (the one bank_command follows),
# which a failed attempt leaves unchanged; N = 0 and downrange = cost = NaN when no plan
# is in force. The plan_approach service returns its own attempt's path, also when it
# failed (NOT_CONVERGED: the last iterate; N = 0 when nothing was solved).
# Frames: positions and headings are in the ENU frame named by header.frame_id;
# headings follow REP-103 (yaw counter-clockwise from east).

# Status constants (nondimensional codes).
uint8 STATUS_OK=0              # converged; the arrays hold the plan
uint8 STATUS_NOT_CONVERGED=1   # solver stopped before its tolerance (see the header above for the arrays)
uint8 STATUS_INFEASIBLE=2      # no path of the requested length / turn exists
uint8 STATUS_INVALID_INPUT=3   # the input state or request was malformed (NaN, airspeed <= 0, ...)
uint8 STATUS_STALE=4           # the aircraft state was older than the allowed age
uint8 STATUS_NO_PLAN=5         # no plan has been made yet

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

# Wall-clock time spent planning (s).
float64 solve_time

# Turn direction of the plan: one of the TURN_* constants above (nondimensional).
int8 turn_direction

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
