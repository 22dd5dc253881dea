"""Many captures: sweeps, their plans, workers, resume and summary, and the regression run."""
