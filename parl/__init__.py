"""parl: potential-field action representations for contact-rich RL."""

from parl.envs.gym import register_envs

register_envs()
