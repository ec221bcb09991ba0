"""auvbench.baselines: scripted planners (APF, MPF-VS, ablations, reference)."""
