"""The model, above the runtime (:mod:`fql.runtime`): the world, the fuzzy inference system,
fuzzy Q-learning, its trainer, greedy policies and the paper's protocols. It imports only the
runtime of the rest of the package."""
