"""Files in and out: scenario schema and reader, model files, records (CSV/NPZ), JSON."""
