"""Training: run folders, checkpoints, logging, distributed setup and the three trainers."""
