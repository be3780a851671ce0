"""The report's template and the list of what the model does not include."""
