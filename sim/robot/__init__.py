"""The simulated robot as its controller sees it: servos, encoders, F/T sensors, stance.

Owns `SimRobot` (`sim_robot`), the joint servos with gravity feed-forward (`servo`), the wrist
wrench estimate (`wrench`) and goal postures re-stood on the controller's stance (`stance`).
May import: `planecal.sim.world`, `planecal.sim.ik`, `planecal.models`.
"""
