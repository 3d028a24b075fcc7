"""Worked examples: a domain family and a suite added as a user adds theirs."""
