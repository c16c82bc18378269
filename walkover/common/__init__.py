"""Plumbing every layer shares: atomic file output, JSON-safe values, `name=value` lists and argument checks."""
