# @package env.task
# Tight-clearance peg-in-hole (parl.tasks.peg_in_hole with its geometry fields set): the same
# 20 mm peg, task and Table I randomization as task=peg_in_hole, into a hole of 0.25 mm radial
# clearance with a 0.5 mm 45-degree rim chamfer, 23 mm deep. The clearance and depth follow
# IndustReal's 16 mm round peg and hole (Tang et al., "IndustReal: Transferring Contact-Rich
# Assembly Tasks from Simulation to Reality", RSS 2023; asset file
# assets/industreal/yaml/industreal_asset_info_pegs.yaml of isaac-sim/IsaacGymEnvs: peg 15.983 mm,
# hole 16.5 mm in diameter -> 0.26 mm radial; hole depth 23 mm). That file gives no chamfer: the
# 0.5 mm is our choice of a small lead-in. The faceted (32-gon) peg and opening leave a smallest
# wall gap of 0.298 mm (parl.tasks.peg_in_hole.scene.BlockGeometry.min_wall_gap). The goal
# estimate error stays Table I's 1.5 mm: six times the clearance, so the hole must be found by contact.
defaults:
  - /declared/task/peg_in_hole@_here_   # the task's fields and defaults: its config class (parl.config_schema)
  - _self_

radial_clearance: 0.00025     # hole radius - peg radius, m
chamfer: 0.0005               # 45-degree rim chamfer, width = depth, m
hole_depth: 0.023             # blind hole depth, m
success_lateral_tol: 0.00125  # ... and tip within this of the hole axis (clearance + 1 mm, as the paper's 1.8 + 1)
