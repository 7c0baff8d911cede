"""The computations of the reproduction items that are model calls or example code, one module per chapter."""
