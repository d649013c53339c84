"""Model files: TOML read and checked, section by section, into the model's vocabulary."""
