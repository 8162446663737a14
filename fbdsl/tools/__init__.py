"""Tools over compiled controllers: bench, sweep, explain, plots of fuzzy sets."""
