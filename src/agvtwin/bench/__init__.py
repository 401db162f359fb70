"""Benchmarks: commands that measure speed and quality (``agvtwin bench ...``), never tests."""
