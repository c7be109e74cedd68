# Kinematic state of the aircraft, as the guidance needs it.
# Frames: every position and heading is in the local ENU (east-north-up) frame
# named by header.frame_id; headings follow REP-103 (yaw counter-clockwise from east).

# header.stamp: time of validity of the state (s, ROS time).
# header.frame_id: the ENU frame in which position is expressed.
std_msgs/Header header

# Position of the aircraft (m, ENU in header.frame_id; x = east, y = north, z = altitude).
geometry_msgs/Point position

# Track heading (rad, ENU yaw of the ground track, counter-clockwise from east; any finite value, taken modulo 2 pi).
float64 heading

# True airspeed (m/s, > 0).
float64 airspeed

# Bank (roll) angle (rad, REP-103 body roll about the forward axis: right wing down positive).
float64 bank_angle
