# Closed-loop scenario for homotopy_guidance_sim (and the params file of its recorded bag).
# Two sections: "scenario" (initial state, aircraft: the point mass's roll response and each
# JSBSim model's best glide; optional wind and sensors, see homotopy_guidance/scenario.py) and the
# guidance node's ROS 2 parameters ("homotopy_guidance: ros__parameters", usable as
# homotopy_guidance_replay --params of the point-mass flight).
# Units: m, rad, s, m/s (ENU, REP-103 heading counter-clockwise from east).
scenario:
  description: >
    Seed Fig. 3 (downwind_right) in a 10 m/s wind from the north: a crosswind from the left on final
    (blowing toward the south, across the runway course 0). The still-air planner does not plan
    for it: the scenario shows the gap until the guidance plans in the air mass (issue 19).
  initial: {x: -2000.0, y: -1000.0, heading: 2.356194490192345, airspeed: 55.0, altitude: 600.0}
  aircraft:
    point_mass:
      bank_lag: 0.3                 # s, first-order roll response
      max_roll_rate: 0.2617993877991494  # 15 deg/s
    jsbsim:  # engine out: best-glide TAS and measured glide ratio (the guidance then plans a glide at it)
      c172p: {airspeed: 40.5, glide_ratio: 10.40}
      c182: {airspeed: 43.0, glide_ratio: 10.51}
  wind: {east: 0.0, north: -10.0}
  expect: {}
homotopy_guidance:
  ros__parameters:
    frame_id: map
    runway:
      x: 0.0
      y: 0.0
      course: 0.0                 # landing towards the east
      elevation: 0.0
    limits:
      max_bank: 0.5235987755982988        # 30 deg
      max_roll_rate: 0.17453292519943295  # 10 deg/s
    turn: auto
    solver:
      nodes: 100
      steps: 10
    command_rate: 20.0
    replan_period: 1.0            # s: the deployed default (config/guidance.yaml)
    input_timeout: 1.0
    replan_deviation: 30.0
    downrange:
      mode: fixed
      length: 6500.0
