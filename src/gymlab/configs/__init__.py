"""The typed experiment config, resolved once at the edge from presets, YAML files and overrides."""
