"""Learning agents built from an env's specs."""
