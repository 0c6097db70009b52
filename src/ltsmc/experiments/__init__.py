"""Scenario files, the paper's experiment and its report."""

from .scenario import (Scenario, Simulation, load_scenario, parse_scenario,
                       resolve_scenario_arg, shipped_scenario_path, shipped_scenarios)

__all__ = ["Scenario", "Simulation", "load_scenario", "parse_scenario", "shipped_scenarios",
           "shipped_scenario_path", "resolve_scenario_arg"]
