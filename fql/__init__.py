"""fql: footstep planning for a biped by fuzzy Q-learning (Sabourin et al., ICINCO 2008).

The simulator (:mod:`fql.env`), the fuzzy inference system (:mod:`fql.fis`), the batched
fuzzy Q-learning agent and trainer (:mod:`fql.agent`, :mod:`fql.train`), greedy policies
(:mod:`fql.policy`) and the paper's protocols (:mod:`fql.protocols`).
"""

from fql.config import PAPER, FQLConfig
from fql.env import OUTCOMES, BatchStepOverEnv, StepOverEnv, simulate_sequence
from fql.fis import RuleBase, StrongPartition
from fql.model_io import SavedModels, load_models, save_models
from fql.policy import GreedyPlanner
from fql.protocols import (
                           TrainedAgents,
                           evaluate_agents,
                           random_velocity_trials,
                           success_rate,
                           test_velocities,
                           trace_episode,
                           train_agents,
)
from fql.velocity import ConstantVelocity, NoisyVelocity, UniformConstantVelocity

__all__ = [
    "PAPER", "FQLConfig", "OUTCOMES", "BatchStepOverEnv", "StepOverEnv", "simulate_sequence",
    "RuleBase", "StrongPartition", "SavedModels", "load_models", "save_models", "GreedyPlanner",
    "TrainedAgents", "evaluate_agents", "random_velocity_trials", "success_rate",
    "test_velocities", "trace_episode", "train_agents", "ConstantVelocity", "NoisyVelocity",
    "UniformConstantVelocity",
]
__version__ = "0.1.0"
