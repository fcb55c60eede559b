"""The real experiment: a person at a force-feedback wheel, the assist in the loop at 1 kHz.

``clock`` holds the period (absolute deadlines, sleep then spin); ``loop`` runs the one
closed-loop step of :mod:`coopsteer.sim.step` on its own thread and supervises it;
``devices`` are the wheels and inputs behind one small interface; ``observer`` estimates the
hand torque of a wheel without a torque sensor; ``safety`` limits the motor torque and turns
every fault into zero torque; ``logger`` streams the log to disk; ``view`` draws the driver's
view; ``session`` is the paper's protocol. See ``docs/realtime.md``.
"""
