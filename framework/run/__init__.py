"""Scenarios and the runs made of them.

- ``scenario``: one TOML file -> an Experiment (nominal model, plugins, transport, the plant);
  the shipped scenarios are in ``scenarios/``;
- ``runner``: a scenario run as the command line runs it, and its result;
- ``transports``: transports by kind, as the commands choose them;
- ``comparison``: the paper's comparison (section 8) on one scenario.
"""
