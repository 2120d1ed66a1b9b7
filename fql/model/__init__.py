"""The model, the lowest layer: the world, the fuzzy inference system, fuzzy Q-learning, its
trainer, greedy policies, the paper's protocols and the statistics over seeds they report.
It imports nothing else of the package."""
