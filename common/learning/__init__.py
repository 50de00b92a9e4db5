"""Training: the loss as a sum of terms (`losses`), the trainer that applies them (`trainer`) and the
learner's checkpoints."""
