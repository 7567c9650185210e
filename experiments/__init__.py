"""Experiment runners and the command line (``python -m experiments``).

Imports both renderers (``fastpath``, ``groundtruth``) and the shared ``scene``.
"""
