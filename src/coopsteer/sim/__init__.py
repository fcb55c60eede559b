"""The closed loop: one step (Fig. 1 of the paper), offline runs and batches, and the log schema."""
