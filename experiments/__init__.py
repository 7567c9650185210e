"""Experiment runners and the command line (``python -m experiments``; :mod:`experiments.cli`, one module per
verb in :mod:`experiments.verbs`).

Imports both renderers (``fastpath``, ``groundtruth``) and the shared ``scene``.
"""
