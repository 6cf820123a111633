"""Experiments that reproduce the paper's tables (training, evaluation and the Markdown report)."""
