"""Evaluation: transition metrics and context checks that use the corpus's structured labels."""
