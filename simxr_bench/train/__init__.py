"""Training loops for the methods (distillation from a teacher)."""
