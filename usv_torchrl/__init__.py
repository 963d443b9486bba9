"""usv-torchrl."""
