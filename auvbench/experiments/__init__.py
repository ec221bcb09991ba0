"""auvbench.experiments: evaluation harness, metrics, statistics, tables, figures, CLI."""
