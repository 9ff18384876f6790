"""Benchmarks: ``python -m antenna bench NAME [--json PATH]``. Each measures the engine and a
baseline in the same run and reports their ratio."""
