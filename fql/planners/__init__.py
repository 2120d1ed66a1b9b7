"""Planners built on the model: the exact bound at constant velocity, the DP optimum under
random velocity, A* search and tabular Q-learning. Imports only :mod:`fql.model`."""
