"""Replay: what loads checkpoints (or builds scripted policies) and runs episodes with them.

``critic``      the critic checks; `--returns` compares the critics with returns on replay data
``probe``       the evaluation episodes of one checkpoint, step by step (critic slices, incentives)
``failures``    why evaluation episodes of a checkpoint failed, replayed
``video``       one evaluation episode rendered to MP4
``heldout``     the held-out evaluation of selected checkpoints (or of a run record's exports)
``policies``    the policy a replay tool runs: from a checkpoint or an exported policy dir
``transfer``    exported policies through the deployment runtime on the simulated (or franky) robot
``scripted``    scripted reference policies on the evaluation grid
``validation``  physics validation of the simulation (scripted trajectories)

It sits above training and export (parl.layers); parl.report reads the files these write.
"""
