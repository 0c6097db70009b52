"""Robustness studies: seeded Monte Carlo over a grid of scenario settings, resumable."""

from .analysis import describe, paired
from .run import run_study
from .spec import Study, load_study, parse_study, shipped_studies

__all__ = ["Study", "load_study", "parse_study", "shipped_studies", "run_study", "describe",
           "paired"]
