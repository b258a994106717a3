"""Offline tools: baselines, benchmarks and the paper reproduction (not part of the installed package)."""
