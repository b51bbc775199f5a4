"""Experiments that regenerate the paper's figures and tables as plain data (dicts of numbers)."""
