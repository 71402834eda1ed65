"""The paper's contact experiment played on the simulated robot.

Owns control episodes (`episode`), free motions and their timing (`free_motion`, `zmp`), the
admittance contact state machine (`contact`) and its result (`contact_result`), the safety and
truth monitor (`monitor`), position holds (`hold`), the entry points (`play`) and batches of
random targets (`batch`). May import: `planecal.sim.world`, `planecal.sim.ik`,
`planecal.sim.robot`, `planecal.models`.
"""
