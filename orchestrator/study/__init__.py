"""The study layer: batches, extreme statistics, operability studies and their figures."""
