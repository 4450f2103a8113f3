"""Rollout: a policy's deterministic episodes in an env, measured.

``grid``    the evaluation's episodes (the task's grid positions x trials, or its own draw), run
            through the env's numpy halves and measured by parl.evaluation's metrics

Training's evaluations (parl.training.loop), the replay tools and the benchmarks all run these
episodes; none of them owns them, so they sit here, above the envs and below training (parl.layers).
"""
