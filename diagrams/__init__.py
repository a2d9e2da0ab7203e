"""Diagrams and programs: the simulated station, the experiments and the command line."""
