"""A user assist in ten lines: a proportional-derivative pull to the target lane's centre.

Run it: ``coopsteer run --condition examples/my_assist.py:my_assist``; set its values in the
settings' ``[assist.user]`` table (``k_nm_per_m = 0.6``).
"""

from coopsteer.assist.user import assist


@assist(params={"k_nm_per_m": 0.5, "d_s": 0.8}, state=("peak_nm",))
def my_assist(m, p, s):
    """Torque [N*m] = K (e - D ydot), e the error to the target lane's centre [m]."""
    e = m.side * m.lane_width_m * m.target_lane - m.y
    tau = p.k_nm_per_m * (e - p.d_s * m.ydot)
    s.peak_nm = max(s.peak_nm, abs(tau))
    return tau, p.k_nm_per_m, m.target_lane, 1.0
