"""Results and sweep folders on disk, read and written in one place: atomic files, the folder lock,
records, checkpoints and continuation, metadata, and the `Results` type every reader uses."""
