"""The `.flsys` grammar, installed as the package data `facelsys.grammar` (see pyproject.toml)."""
