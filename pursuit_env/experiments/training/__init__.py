"""Training: SB3 evaders and pursuers, the training report, and RLlib (the composition root)."""
