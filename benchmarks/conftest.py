"""Benchmarks are run on purpose (outside ``testpaths``):

    python -m pytest benchmarks/ --benchmark-only

Results are compared as ratios within one run; see docs/benchmarks.md.
"""
