"""The scenario layer: the scenario schema, one scenario run monolithic or coupled, and its results."""
