# A learner from outside parl (tests/external_learner/counting_sac.py), found by Hydra through the
# search path:  python -m parl.main algo=counting_sac 'hydra.searchpath=[file://<this dir>/..]'
# with counting_sac.py importable (PYTHONPATH=<dir of counting_sac.py>). Its other fields are SAC's;
# `counted` is its own (declared by its config class, CountingSACConfig).
defaults:
  - sac
  - _self_

name: counting_sac                    # the name it registers under (its @register)
cls: counting_sac.make_counting_sac   # dotted path of the factory, imported when the config is read
counted: [update, sync_policy, deterministic_policy, export_description]   # its own field (CountingSACConfig)
