"""What is run: the report's experiments, one module each that exports
``EXPERIMENT`` (experiment.Experiment: its runs, typed result, figures and
claims), listed in registry.py and run by reproduce.py; the robots the
sweeps, the bench and the report know (robot_registry.py); the runs several
users share and the presets (declarations.py); the sweeps (sweeps.py) and
the reference tapes (tapes/)."""
