"""Training: the shared loop, the run folder, logging, distributed setup and one trainer per stage."""
