# Closed-loop scenario for homotopy_guidance_sim (and the params file of its recorded bag).
# Two sections: "scenario" (initial state, aircraft: the point mass's roll response and each
# JSBSim model's best glide; optional wind and sensors, see homotopy_guidance/scenario.py) and the
# guidance node's ROS 2 parameters ("homotopy_guidance: ros__parameters", usable as
# homotopy_guidance_replay --params of the point-mass flight).
# Units: m, rad, s, m/s (ENU, REP-103 heading counter-clockwise from east).
scenario:
  description: >
    Engine-out glide on a long straight-in: 6 km out, 400 m right of the centreline, heading
    along the runway, 660 m above it; gliding at 12 to 15 m over the threshold with the 10 m reserve,
    the path is about 7.4 km (6.5 km at the c172p's 10.4): S-turns to spend the height, the 500 m final.
  initial: {x: -6000.0, y: -400.0, heading: 0.0, airspeed: 55.0, altitude: 660.0}
  aircraft:
    point_mass:
      bank_lag: 0.3
      max_roll_rate: 0.2617993877991494
    jsbsim:  # engine out: best-glide TAS and measured glide ratio (the guidance then plans a glide at it)
      c172p: {airspeed: 40.5, glide_ratio: 10.40}
      c182: {airspeed: 43.0, glide_ratio: 10.51}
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
      mode: glide
      length: 6000.0
    glide_ratio: 12.0
