"""The gait value (a VHC q = sigma(theta) and its predicted limit cycle), its file, its specifications
(margins and budgets) and the checks that recompute its claims from its samples."""
