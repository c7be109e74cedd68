"""The path following's step response on the real JSBSim c172p, engine out (its autopilot's roll loop in the loop)."""

from __future__ import annotations

from homotopy_guidance import following_sim
from homotopy_guidance.following import FollowingParams
from homotopy_guidance.jsbsim_aircraft import JSBSimAircraft


def test_a_50_m_step_offset_converges_without_overshoot_beyond_10_percent_within_the_bank_limit():
    ac = JSBSimAircraft("c172p")
    params = FollowingParams()
    r = following_sim.fly_step(ac, params, offset=50.0, airspeed=ac.glide_speed)
    assert r.overshoot <= 0.10, r
    assert r.settling_time < 30.0, r
    assert r.max_bank <= params.max_bank and r.max_command <= params.max_correction + 1e-12, r
    assert r.max_command_rate <= params.max_roll_rate + 1e-9, r
