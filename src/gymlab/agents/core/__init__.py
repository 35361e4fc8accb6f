"""What every algorithm shares: batching over runs, the trainer base, networks, torch-equal optimizers,
records, config fields and run keys. Importing this package does not import JAX."""
