"""Scenario files: YAML schema, loading with file:line errors, signals, units.

The checker (Checker, mappings, kind_of, expect_item, load_yaml) is public: the cross-run
claims files and the figure files are read with it, so their mistakes read the same."""
from .errors import ScenarioError, did_you_mean
from .schema import Checker, Scenario, expect_item, kind_of, load, mappings, parse
from .yamlnodes import load_yaml

__all__ = ["ScenarioError", "Scenario", "load", "parse", "Checker", "mappings", "kind_of",
           "expect_item", "load_yaml", "did_you_mean"]
