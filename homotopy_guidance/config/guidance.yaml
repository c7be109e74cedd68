# Deployed parameters of the homotopy_guidance node (ROS 2 params file): the schema's defaults
# (homotopy_guidance/homotopy_guidance/params.py; a test keeps the two equal), for an engine-out
# light aircraft. Every parameter, with its range: docs/node.md, or `homotopy_guidance_node --help`.
#   homotopy_guidance_node --ros-args --params-file homotopy_guidance/config/guidance.yaml
# Installed as share/homotopy_guidance/config/guidance.yaml. Units: m, rad, s, Hz, m/s.
# Floating-point values need a decimal point (ROS parameters are strictly typed).
# Set per installation: the runway (or runway.latitude / longitude / heading_deg with
# frame_origin.*). Set per aircraft: glide_ratio, glide.induced_share and the limits.
homotopy_guidance:
  ros__parameters:
    frame_id: map                 # ENU frame of inputs and outputs (configure-time only)
    runway:
      x: 0.0                      # threshold east in frame_id (m)
      y: 0.0                      # threshold north in frame_id (m)
      course: 0.0                 # landing direction, ENU yaw (rad, counter-clockwise from east)
      elevation: 0.0              # threshold elevation (m, datum of position z)
      arrival_height: 15.0        # a gliding plan arrives this high over the threshold (m)
    downrange:
      mode: glide                 # glide: the path spends the height; fixed: downrange.length
                                  # (tests, and stacks that compute their own energy)
      length: 6000.0              # fixed mode only: first plan's path length (m)
    glide_ratio: 9.0              # E0, still air, wings level: a light single glides at 9-10; SET PER AIRCRAFT
    glide:
      induced_share: 0.5          # f: a bank phi costs E0 / (1 + f tan^2 phi)
      reserve: 10.0               # height kept for model error and path following (m)
    final:
      length: 500.0               # straight, wings-level final before the threshold (m)
      min_height: 60.0            # no new plan (no turn) below this height above the runway (m)
    limits:
      max_bank: 0.5235987755982988        # 30 deg (rad)
      max_roll_rate: 0.17453292519943295  # 10 deg/s (rad/s)
      planning_margin: 0.08726646259971647  # plans bank at most max_bank - 5 deg (rad)
      command_margin: 0.04363323129985824   # commands bank at most max_bank - 2.5 deg (rad)
    turn: auto                    # auto | left | right
    wind:
      source: topic               # topic (the wind topic, these while it has none) | parameter
      east: 0.0                   # air-mass velocity east, blowing toward (m/s)
      north: 0.0                  # air-mass velocity north, blowing toward (m/s)
    solver:
      nodes: 100                  # discretisation nodes (configure-time only)
      steps: 10                   # RK4 steps over alpha per homotopy solve (the paper: 20)
    command_rate: 20.0            # bank_command rate (Hz, configure-time only)
    replan_period: 1.0            # s
    input_timeout: 1.0            # s; older input is STALE (wings level)
    airspeed: 0.0                 # m/s override of the measured speed; 0 = measured
    envelope:
      radius: 50000.0             # largest accepted distance from the threshold (m)
    replan_deviation: 30.0        # m off the plan that triggers a replan
    autostart: true               # configure + activate at start-up
