"""The study over training seeds: its options and tables, the runner, the data it reads back,
the report and the few-seed statistics (rliable)."""
