"""How close gymlab is to the study's own stack: torch.optim's steps, update parity with the PyTorch
reference, validation runs, and the record the report reads."""
