"""The controller's model and its whole-body differential IK (both soles held).

Owns the planning model (`planning_model`: floating-base Pinocchio TALOS with contact frames), the
IK (`whole_body_ik`), its constrained least-squares solver (`kkt`) and option/result types
(`types`). May import: `planecal.models`, `planecal.sim.vec`, `planecal.errors`. No MuJoCo.
"""
