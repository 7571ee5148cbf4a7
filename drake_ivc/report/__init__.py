"""What is shown, and shared by every experiment's own figures and claims:
the Claim and its page, plotting helpers (the sole, ZMP paths, a run's
figures, the basin map, the push envelope), the Meshcat replays and the
diagram SVG. Nothing here decides a number, and nothing here imports
experiments/ (the experiments import it): changing it never invalidates a
stored result."""
