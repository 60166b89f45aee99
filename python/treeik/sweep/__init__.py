"""Experiments at scale: ``treeik sweep`` runs every combination of a TOML spec (scenarios x presets x
operators x parameter grids x seeds) in local processes or on a Dask cluster, and ``treeik report``
summarises the results folder as Markdown with PNG plots."""

from treeik.sweep.spec import Run, Spec, SpecError, StopRule, load_spec, parse_spec

__all__ = ["Run", "Spec", "SpecError", "StopRule", "load_spec", "parse_spec"]
