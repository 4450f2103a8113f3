# @package _global_
# Ablation: every interface through PA-RL's bounded reference (sat v_max, lead l_max, workspace X),
# as parl did before protocol v2. The paper gives that reference to the APF module only (Sec.
# Motion Planning and Control); TCP-Pose/VICES then move at most v_max * 16 ms = 0.48 mm per
# decision instead of their +-2 mm, and VICES's spring force is capped at K * l_max. One sweep
# against the default runs shows whether PA-RL's advantage comes from the field or from the
# bounded reference (docs/design.md, "Reference bounds").
#   python -m parl.main -m experiment=shared_reference            (4 interfaces x seeds 0, 1, 2)
#   python -m parl.main experiment=shared_reference action=tcp_pose   (one run)
action:
  reference_bounds: [v_max, l_max]
hydra:
  sweeper:
    params:
      action: apf,tcp_vel,tcp_pose,vices
      seed: 0,1,2
