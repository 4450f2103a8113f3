"""parl: potential-field action representations for contact-rich RL."""
