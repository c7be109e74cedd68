# Bank-angle command for the autopilot roll loop, sampled from the current ApproachPath.
# Bank follows from curvature by the coordinated-turn relation |tan(phi)| = |kappa| V^2 / g;
# with the REP-103 sign (right wing down positive) tan(phi) = -kappa V^2 / g, so a left
# turn (kappa > 0) commands phi < 0.

# Status constants (same values as ApproachPath: ROS messages cannot share constants).
uint8 STATUS_OK=0              # command taken from a converged, fresh plan
uint8 STATUS_NOT_CONVERGED=1   # plan solver did not reach its tolerance
uint8 STATUS_INFEASIBLE=2      # no path of the requested length / turn exists
uint8 STATUS_INVALID_INPUT=3   # the input state or request was malformed (NaN, airspeed <= 0, ...)
uint8 STATUS_STALE=4           # the aircraft state used is older than the allowed age
uint8 STATUS_NO_PLAN=5         # no plan is available yet

# header.stamp: time the command is valid for (s, ROS time).
# header.frame_id: the ENU frame of the plan the command was sampled from.
std_msgs/Header header

# Commanded bank angle (rad, REP-103 roll: right wing down positive).
float64 bank_angle

# Commanded bank rate, d bank_angle / dt (rad/s, REP-103 sign).
float64 bank_rate

# Path length left to fly along the plan from the current point (m; 0 when no plan is followed).
float64 remaining_downrange

# Height margin of the plan followed (m of height; + = surplus over the arrival height at the
# threshold; NaN when no plan is followed).
float64 height_margin

# Validity of this command: one of the STATUS_* constants above (nondimensional).
uint8 status
