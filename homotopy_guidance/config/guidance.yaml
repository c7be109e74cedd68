# Default parameters of the homotopy_guidance node (ROS 2 params file).
#   homotopy_guidance_node --ros-args --params-file homotopy_guidance/config/guidance.yaml
# Installed as share/homotopy_guidance/config/guidance.yaml. Units: m, rad, s, Hz.
# Floating-point values need a decimal point (ROS parameters are strictly typed).
homotopy_guidance:
  ros__parameters:
    frame_id: map                 # ENU frame of inputs and outputs (configure-time only)
    runway:
      x: 0.0                      # threshold east (m)
      y: 0.0                      # threshold north (m)
      course: 0.0                 # landing direction, ENU yaw (rad, counter-clockwise from east)
      elevation: 0.0              # threshold elevation (m, datum of position z)
    downrange:
      mode: fixed                 # fixed | glide
      length: 6000.0              # first plan's path length in fixed mode (m)
    glide_ratio: 12.0             # glide mode: downrange = glide_ratio * (z - runway.elevation)
    limits:
      max_bank: 0.5235987755982988      # 30 deg (rad)
      max_roll_rate: 0.17453292519943295  # 10 deg/s (rad/s)
    turn: auto                    # auto | left | right
    solver:
      nodes: 100                  # discretisation nodes (configure-time only)
      steps: 10                   # RK4 steps over alpha per homotopy solve (the paper: 20; README)
    command_rate: 20.0            # bank_command rate (Hz, configure-time only)
    replan_period: 1.0            # s
    input_timeout: 1.0            # s; older input is STALE (wings level)
    airspeed: 0.0                 # m/s override of the measured speed; 0 = measured
    envelope:
      radius: 50000.0             # largest accepted distance from the threshold (m)
    replan_deviation: 30.0        # m off the plan that triggers a replan
    autostart: true               # configure + activate at start-up
