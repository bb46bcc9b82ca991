"""Release generation: spec, planning, the per-sample pipeline, commit, packaging and verification."""
