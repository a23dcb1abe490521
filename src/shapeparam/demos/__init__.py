"""Demonstrations: short scripts over public library calls, with figures and reports."""
