"""Scoring recorded runs: TF from bags, offline scoring, DARPA reports, sweeps, the CI gate, reports, plots; imports the base modules, core and bags."""
