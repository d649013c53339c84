"""How the loads hang: named structural alternatives for what the paper leaves unstated, compared with its
Discussion (``cranegen model-form``, docs/model-form.md).  Builds on ``cycle`` (scenarios, indicators),
``sweep`` (the runs, resumable) and ``calibration`` (the paper's lumped numbers and the quick refit of an
alternative that changes the lumped mass's own run)."""
