"""Reproduce the paper's section IV: ``ellipgrasp reproduce --out DIR``."""

from ellipgrasp.studies.reproduce.report import run_reproduction

__all__ = ["run_reproduction"]
