"""Results folders: the store, the records, metrics.parquet."""
