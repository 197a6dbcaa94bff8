"""Evaluation: rolling imitators through motions and tabulating the metrics."""
